//! Accuracy of the default solver settings (the Taylor series for the paper model) against
//! DOP853 at rtol 1e-12, on a spread of the bench workload, and the cost of the defaults and of
//! DOP853 (so an efficiency regression fails).

use hydrosweep::bench::{accuracy, workload_cases};
use hydrosweep::simulate::{simulate, MethodKind, SolverSettings};
use hydrosweep::model::{Direction, OilCatalog, Params};

#[test]
fn defaults_meet_the_accuracy_bounds_on_the_bench_workload() {
    // Every 23rd case: 346 cases spread over H, oils, directions, bores, k_delta and k_l.
    let cases: Vec<_> = workload_cases(None).into_iter().step_by(23).collect();
    assert!(cases.len() > 300);
    let s = SolverSettings::default();
    let a = accuracy(&cases, &s, &SolverSettings::reference(s.method));
    println!("{a:?}");
    assert!(a.within_bounds(), "outside the accuracy bounds (bench::Accuracy::within_bounds): {a:?}");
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
    let a = accuracy(&cases, &s, &SolverSettings::reference(s.method));
    println!("{a:?}");
    assert!(a.within_bounds(), "{a:?}");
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
    assert!(a5.zeta_sim > 1e-2, "{a5:?}");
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
    let single = accuracy(&cases, &s, &r);
    println!("single {single:?}");
    assert!(single.within_bounds(), "{single:?}");
    let batched = hydrosweep::bench::accuracy_batched(&cases, &s, &r, 1);
    println!("batched {batched:?}");
    assert!(batched.within_bounds(), "{batched:?}");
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
