//! Accuracy of the default solver settings (the Taylor series for the paper model) against
//! DOP853 at rtol 1e-12, on a spread of the bench workload, and the cost of the defaults and of
//! DOP853 (so an efficiency regression fails).
//!
//! Two assertions per check: the MODEL.md bounds (Solver, `bench::Accuracy::within_bounds`:
//! f_sim 1e-6, x_amplitude, x_center and v_max 1e-4, pressure extremes 1e-4, zeta_sim 1e-2),
//! which are what a user relies on, and per-method regression bounds at 2-2.6x the errors
//! measured on these very cases (issue 22), so that an accuracy regression of a few times
//! fails here although it would still sit 30-1,800x inside the MODEL.md bounds. The runs are
//! deterministic (a run's outputs depend on its inputs and settings alone, MODEL.md, Batched
//! runs), so a measured error is the same on every machine up to libm's last bits.
//!
//! Measured 2026-12-17 (model version 7, Taylor order 22, θ 2.8; the same numbers are printed
//! by `cargo test --release --features fault-injection --test accuracy -- --nocapture`). Which
//! perturbation each bound catches, tried the same day on these cases:
//! - rtol 10x looser (2e-7): every Taylor bound of the 346-case spread fails (f_sim 7.4x,
//!   zeta_sim 3.9x, x_amplitude 5.2x, x_center 3.9x, pressures 10x, v_max 2.6x the measured
//!   error) and DOPRI5's x_amplitude, pressure and v_max bounds (6-7x).
//! - The Taylor cases near the swing's null and with ramps, and DOP853 everywhere, do not move
//!   with rtol (identical at 10x, 100x and 1000x for the former, within 1.6x for DOP853): their
//!   step is the step cap (ω·h ≤ θ, MODEL.md, Solver), and so is their error. Their bounds
//!   catch a change of the cap or of the series/controller instead: with `MAX_OMEGA_H_TAYLOR`
//!   2.8 → 3.0 and DOP853's `MAX_OMEGA_H_HOLD`/`_MOVING` 0.75/0.55 → 0.9/0.66 (a temporary
//!   edit, not kept) every check but DOPRI5's failed: the spread's Taylor f_sim and
//!   x_amplitude (2.4x), near the null Taylor x_amplitude 26x, with ramps the pressures 9x,
//!   DOP853's f_sim, x_amplitude, x_center, pressures and v_max 1.2-4x.

use hydrosweep::bench::{accuracy, accuracy_batched, workload_cases, Accuracy};
use hydrosweep::simulate::{simulate, MethodKind, SolverSettings};
use hydrosweep::model::{Direction, OilCatalog, Params};

/// The metrics of `a` above their regression bound in `bound`, by name.
fn above(a: &Accuracy, bound: &Accuracy) -> Vec<String> {
    let pairs = [
        ("f_sim", a.f_sim, bound.f_sim),
        ("zeta_sim", a.zeta_sim, bound.zeta_sim),
        ("x_amplitude", a.x_amplitude, bound.x_amplitude),
        ("x_center", a.x_center, bound.x_center),
        ("p_extremes", a.p_extremes, bound.p_extremes),
        ("v_max", a.v_max, bound.v_max),
    ];
    pairs.iter().filter(|(_, x, b)| !(x <= b)).map(|(n, x, b)| format!("{n} {x:.3e} > {b:.1e}")).collect()
}

/// Both assertions: the MODEL.md bounds, then the regression bounds.
fn check(what: &str, a: &Accuracy, regression: &Accuracy) {
    println!("{what}: {a:?}");
    assert!(a.within_bounds(), "{what}: outside the MODEL.md accuracy bounds (bench::Accuracy::within_bounds): {a:?}");
    let bad = above(a, regression);
    assert!(bad.is_empty(), "{what}: an accuracy regression (above 2-2.6x the errors measured 2026-12-17): {}", bad.join(", "));
}

/// Taylor (the default), every 23rd bench case, single runs and batched (the same numbers: a
/// lane is a run of its own). Measured: f_sim 4.15e-10, zeta_sim 1.93e-4, x_amplitude
/// 1.36e-7, x_center 2.63e-7, pressures 3.67e-8, v_max 5.34e-8.
const TAYLOR_SPREAD: Accuracy = Accuracy { f_sim: 1.0e-9, zeta_sim: 5.0e-4, x_amplitude: 3.4e-7, x_center: 6.5e-7, p_extremes: 9.0e-8, v_max: 1.1e-7 };
/// DOP853 at the default tolerances, the same cases. Measured: f_sim 6.40e-9, zeta_sim
/// 1.06e-3, x_amplitude 2.92e-6, x_center 8.06e-8, pressures 1.24e-7, v_max 7.22e-8.
const DOP853_SPREAD: Accuracy = Accuracy { f_sim: 1.6e-8, zeta_sim: 2.6e-3, x_amplitude: 7.3e-6, x_center: 2.0e-7, p_extremes: 3.1e-7, v_max: 1.8e-7 };
/// DOPRI5 at the default tolerances, every 97th bench case (outside the zeta_sim bound, see
/// its test). Measured: f_sim 3.21e-7, zeta_sim 3.55e-2, x_amplitude 1.56e-4, x_center
/// 8.53e-7, pressures 1.74e-6, v_max 2.27e-6.
const DOPRI5_SPREAD: Accuracy = Accuracy { f_sim: 8.0e-7, zeta_sim: 9.0e-2, x_amplitude: 3.9e-4, x_center: 2.1e-6, p_extremes: 4.4e-6, v_max: 5.7e-6 };
/// Taylor on bench cases 4941..=4943 (near a null of the swing), single and batched.
/// Measured: f_sim 6.86e-11, zeta_sim 4.02e-6, x_amplitude 3.26e-7, x_center 3.13e-7,
/// pressures 3.10e-11, v_max 1.84e-10.
const TAYLOR_NULL: Accuracy = Accuracy { f_sim: 1.7e-10, zeta_sim: 1.0e-5, x_amplitude: 8.0e-7, x_center: 8.0e-7, p_extremes: 8.0e-11, v_max: 4.6e-10 };
/// DOP853 on the same three cases. Measured: f_sim 6.56e-9, zeta_sim 5.65e-4, x_amplitude
/// 3.51e-5, x_center 5.52e-8, pressures 2.98e-9, v_max 3.83e-9.
const DOP853_NULL: Accuracy = Accuracy { f_sim: 1.6e-8, zeta_sim: 1.4e-3, x_amplitude: 8.8e-5, x_center: 1.4e-7, p_extremes: 7.5e-9, v_max: 9.6e-9 };
/// Taylor with t_ramp = 0.5 s, every 61st bench case, single and batched. Measured: f_sim
/// 8.36e-11, zeta_sim 1.33e-5, x_amplitude 9.43e-9, x_center 2.83e-8, pressures 4.51e-10,
/// v_max 5.95e-11.
const TAYLOR_RAMPS: Accuracy = Accuracy { f_sim: 2.1e-10, zeta_sim: 3.3e-5, x_amplitude: 2.4e-8, x_center: 7.0e-8, p_extremes: 1.1e-9, v_max: 1.5e-10 };

#[test]
fn defaults_meet_the_accuracy_bounds_on_the_bench_workload() {
    // Every 23rd case: 346 cases spread over H, oils, directions, bores, k_delta and k_l.
    let cases: Vec<_> = workload_cases(None).into_iter().step_by(23).collect();
    assert!(cases.len() > 300);
    let s = SolverSettings::default();
    let r = SolverSettings::reference(s.method);
    check("taylor single", &accuracy(&cases, &s, &r), &TAYLOR_SPREAD);
    check("taylor batched", &accuracy_batched(&cases, &s, &r, 1), &TAYLOR_SPREAD);
}

#[test]
fn dop853_at_the_default_tolerances_meets_the_bounds() {
    // The alternative method (and the one that integrates every case with an extension term):
    // the same 346 cases at the default tolerances, with its step cap.
    let cases: Vec<_> = workload_cases(None).into_iter().step_by(23).collect();
    let s = SolverSettings { method: MethodKind::Dop853, ..SolverSettings::default() };
    check("dop853 single", &accuracy(&cases, &s, &SolverSettings::reference(MethodKind::Dop853)), &DOP853_SPREAD);
}

#[test]
fn cases_near_a_null_of_the_swing_meet_the_bounds() {
    // Bench cases 4941..=4943 (lower from H = 6.2 m, bore 0.25, k_delta 2e3): the state at the
    // stop nearly equals the hold equilibrium, so the swing is 1.7 µm at x ≈ 6 m, too small for
    // the tolerances to see. Without the step cap (model::MAX_OMEGA_H_HOLD/_MOVING) a single
    // run took ~7 steps per period and missed zeta_sim by 7× and x_amplitude by 3.7×.
    let cases: Vec<_> = workload_cases(None).into_iter().skip(4941).take(3).collect();
    assert!(cases.iter().all(|c| c.inputs.h > 6.19 && c.inputs.h < 6.21 && c.inputs.bore == 0.25));
    let s = SolverSettings::default();
    let r = SolverSettings::reference(s.method);
    check("null taylor single", &accuracy(&cases, &s, &r), &TAYLOR_NULL);
    check("null taylor batched", &accuracy_batched(&cases, &s, &r, 1), &TAYLOR_NULL);
    let d = SolverSettings { method: MethodKind::Dop853, ..s };
    check("null dop853 single", &accuracy(&cases, &d, &r), &DOP853_NULL);
}

#[test]
fn the_same_tolerance_on_dopri5_misses_the_zeta_bound() {
    // Why DOPRI5 is not the default (the default is the Taylor series): at the default
    // tolerances DOPRI5's numerical damping per period is of the order of the physical damping
    // (ζ ~ 1e-5..1e-4), so zeta_sim misses its 1 % bound, while taking several times the
    // default method's steps. (A measured claim about the choice, not a physical law: measured
    // 2026-12, DOPRI5 zeta error ≈ 3e-2 and more than 3× the Taylor series' steps.)
    let cases: Vec<_> = workload_cases(None).into_iter().step_by(97).collect();
    let d = SolverSettings::default();
    let p5 = SolverSettings { method: MethodKind::Dopri5, ..d };
    let a5 = accuracy(&cases, &p5, &SolverSettings::reference(MethodKind::Dop853));
    println!("dopri5 single: {a5:?}");
    assert!(a5.zeta_sim > 1e-2, "{a5:?}");
    let bad = above(&a5, &DOPRI5_SPREAD);
    assert!(bad.is_empty(), "dopri5: an accuracy regression (above 2-2.6x the errors measured 2026-12-17): {}", bad.join(", "));
    let c = &cases[cases.len() / 2];
    let (ot, o5) = (simulate(c, &d), simulate(c, &p5));
    assert!(o5.stats.n_steps > 3 * ot.stats.n_steps, "{} vs {}", o5.stats.n_steps, ot.stats.n_steps);
}

#[test]
fn dop853_step_statistics_of_the_reference_case() {
    // Hoist from H = 5 m, ISO VG32, defaults: ~55 periods of 3.7 Hz in 15 s. Measured 2026-12:
    // n_steps and rejections below; the bounds sit ~20 % above them so that an efficiency
    // regression fails here. The accounting identity is exact for DOP853: 11 stages per attempt,
    // 1 per accepted step, 2 per segment (restart f and the first-step probe), 3 per dense step.
    let c = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let o = simulate(&c, &SolverSettings { method: MethodKind::Dop853, ..SolverSettings::default() });
    let st = o.stats;
    println!("{st:?}");
    assert!(st.n_steps <= STEPS_BOUND, "{st:?}");
    assert!(st.n_rejected <= REJECT_BOUND, "{st:?}");
    let attempts = st.n_steps + st.n_rejected;
    let base = 11 * attempts + st.n_steps + 2 * 2;
    let dense_steps = (st.n_rhs - base) / 3;
    assert_eq!((st.n_rhs - base) % 3, 0, "{st:?}");
    assert!(dense_steps <= st.n_steps);
    // Events (x, v and pressure extrema) take dense output on a good fraction of the steps.
    assert!(dense_steps * 5 > st.n_steps, "{st:?}");
}

// Measured 2026-12 with the step cap (model::MAX_OMEGA_H_HOLD): 549 steps, 0 rejected, 6,985 RHS
// (without it: 503 steps, 51 rejected, 6,994 RHS).
const STEPS_BOUND: u64 = 660; // measured 549
const REJECT_BOUND: u64 = 10; // measured 0

#[test]
fn taylor_steps_follow_the_oscillation() {
    // The same case with the default method, the Taylor series: its step is at most
    // MAX_OMEGA_H_TAYLOR / ω (ω the local angular frequency of the oil springs, within a few %
    // of the hold's 2π f_n_lin over this record), otherwise set by the last two terms against
    // the tolerances. So the steps are at least 15 s · ω / 2.5 (measured 2026-12: 140 against
    // 139.9), none is rejected, and the accounting is exact: one expansion and one f(t1) per
    // step, one f at the start of each of the 2 pieces.
    let c = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let s = SolverSettings::default();
    assert_eq!(s.method, MethodKind::Taylor);
    let o = simulate(&c, &s);
    let st = o.stats;
    println!("{st:?}");
    let omega = 2.0 * std::f64::consts::PI * o.linear.f_n_lin;
    let least = c.inputs.t_end * omega / hydrosweep::model::MAX_OMEGA_H_TAYLOR;
    assert!(st.n_steps as f64 >= 0.97 * least, "{st:?}, at least {least}");
    assert!((st.n_steps as f64) <= 1.15 * least, "{st:?}: more than 15 % above the cap's {least}");
    assert_eq!(st.n_rejected, 0, "{st:?}");
    assert_eq!(st.n_rhs, 2 * st.n_steps + 2, "{st:?}");
    // And a quarter of DOP853's steps on the same case.
    let d = simulate(&c, &SolverSettings { method: MethodKind::Dop853, ..s });
    assert!(4 * st.n_steps < d.stats.n_steps + d.stats.n_steps / 10, "{st:?} vs DOP853 {:?}", d.stats);
}

#[test]
fn taylor_with_valve_ramps_meets_the_bounds() {
    // With ramps (t_ramp = 0.5 s) the valve law is linear on two pieces, so the expansion
    // carries u' (w_1 = s u' v_s − V_1, docs/MODEL.md, Solver), and the pre-stop pressure
    // extrema are roots of s·u(t)·v_s − v with u varying: single runs and batches, against
    // DOP853 at rtol 1e-12, within the same bounds.
    let set = [("t_ramp".to_string(), "0.5".to_string())];
    let cases: Vec<_> = hydrosweep::bench::workload_cases_with(None, &set).unwrap().into_iter().step_by(61).collect();
    assert!(cases.len() > 100 && cases.iter().all(|c| c.inputs.t_ramp == 0.5));
    let s = SolverSettings::default();
    let r = SolverSettings::reference(MethodKind::Dop853);
    check("ramps taylor single", &accuracy(&cases, &s, &r), &TAYLOR_RAMPS);
    check("ramps taylor batched", &accuracy_batched(&cases, &s, &r, 1), &TAYLOR_RAMPS);
}

#[test]
fn taylor_leaves_the_extension_terms_to_dop853() {
    // A case with an extension term on has no expansion: `method = "taylor"` integrates it by
    // DOP853, bit for bit the DOP853 run (single and batched).
    let oils = OilCatalog::default();
    let cases: Vec<_> = (0..4)
        .map(|k| {
            let mut p = Params::new(2.0 + 2.0 * k as f64, Direction::Lower);
            p.set_str("friction_coulomb", "5000").unwrap();
            p.resolve(&oils).unwrap()
        })
        .collect();
    let t = SolverSettings::default();
    let d = SolverSettings { method: MethodKind::Dop853, ..t };
    for c in &cases {
        assert_eq!(format!("{:?}", simulate(c, &t)), format!("{:?}", simulate(c, &d)));
    }
    let refs: Vec<_> = cases.iter().collect();
    let mut ws = hydrosweep::simulate::LaneWorkspace::default();
    let a = hydrosweep::simulate::simulate_group(&refs, &t, &mut ws);
    let b = hydrosweep::simulate::simulate_group(&refs, &d, &mut ws);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    // And the paper model's case is not DOP853's: the series takes a quarter of the steps.
    let p = Params::new(5.0, Direction::Lower).resolve(&oils).unwrap();
    assert!(4 * simulate(&p, &t).stats.n_steps < simulate(&p, &d).stats.n_steps + 50);
}
