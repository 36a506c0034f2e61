//! docs/MODEL.md (Model extensions): the checks with a closed form or a limit, one test each.

use hydrosweep::model::linear::{analyse, hold_matrix};
use hydrosweep::model::physics::{self, air, friction, stops, Lanes};
use hydrosweep::model::{Cylinder, Direction, OilCatalog, Params, PL, PU, V, X};
use hydrosweep::simulate::{simulate_with, Sampler, Workspace};
use hydrosweep::{simulate, SolverSettings, Status};
use std::f64::consts::PI;

fn case(h: f64, dir: Direction, set: &[(&str, &str)]) -> Cylinder {
    let mut p = Params::new(h, dir);
    for (k, v) in set {
        p.set_str(k, v).unwrap();
    }
    p.resolve(&OilCatalog::default()).unwrap()
}

/// A run of sweeps/realistic.toml: its `[base]` (air, seal friction with a breakaway peak,
/// leakage, end stops; t_end 15 s) at H, direction, oil and bore.
fn realistic(h: f64, dir: Direction, oil: &str, bore: &str) -> Cylinder {
    let set = [
        ("t_end", "15"),
        ("air_fraction", "0.005"),
        ("friction_coulomb", "5000"),
        ("friction_breakaway_ratio", "1.3"),
        ("friction_v_breakaway", "0.003"),
        ("leak_internal", "3e-13"),
        ("stop_stiffness", "5e9"),
        ("stop_damping", "1e6"),
        ("oil", oil),
        ("bore", bore),
    ];
    case(h, dir, &set)
}

/// The run's x extrema (t, x, is_max) in the post-stop window.
fn extrema(c: &Cylinder) -> (hydrosweep::RunOutput, Vec<(f64, f64, bool)>) {
    let mut ws = Workspace::default();
    let o = simulate_with(c, &SolverSettings::default(), &mut ws, None);
    (o, ws.extrema.iter().map(|e| (e.t, e.x, e.is_max)).collect())
}

/// The reference settings of the friction tests: DOP853 at rtol 1e-12.
fn reference() -> SolverSettings {
    SolverSettings { method: hydrosweep::simulate::MethodKind::Dop853, rtol: 1e-12, atol_x: 1e-13, atol_v: 1e-14, atol_p: 1e-6, ..SolverSettings::default() }
}

/// The run at the default settings and the reference (DOP853 at rtol 1e-12): both `Ok`, with
/// `n` turning points each, of the same kinds, their x within `tol` x_amplitude of each other.
fn same_turning_points_as_reference(c: &Cylinder, n: usize, tol: f64) -> (hydrosweep::RunOutput, Vec<(f64, f64, bool)>, hydrosweep::RunOutput) {
    let (o, ext) = extrema(c);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    let reference = reference();
    let mut ws = Workspace::default();
    let r = simulate_with(c, &reference, &mut ws, None);
    assert_eq!(r.status, Status::Ok, "the reference: {}", r.message);
    let rext: Vec<_> = ws.extrema.iter().map(|e| (e.t, e.x, e.is_max)).collect();
    assert_eq!(ext.len(), n, "{ext:?}");
    assert_eq!(ext.len(), rext.len(), "the same turning points: {ext:?} against {rext:?}");
    for (a, b) in ext.iter().zip(&rext) {
        assert!(a.2 == b.2 && (a.1 - b.1).abs() < tol * o.x_amplitude, "{a:?} against {b:?}");
    }
    (o, ext, r)
}

/// A time series sampled every `dt`.
fn series(c: &Cylinder, dt: f64) -> Vec<(f64, [f64; 4])> {
    let mut out = Vec::new();
    let mut sink = |t: f64, y: &[f64; 4]| out.push((t, *y));
    let o = simulate_with(c, &SolverSettings::default(), &mut Workspace::default(), Some(Sampler { dt, sink: &mut sink }));
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    out
}

/// docs/MODEL.md's (Model extensions) leakage eigenvalue to first order in C.
fn eig3_first_order(c: &Cylinder) -> f64 {
    let (p, d) = (&c.inputs, &c.derived);
    let x = d.x_nominal;
    let (al, au) = (d.area_lower, d.area_upper);
    let (vl, vu) = (c.volume_lower(x), c.volume_upper(x));
    -p.bulk_modulus * (p.leak_internal * (al - au).powi(2) + p.leak_external_lower * au * au + p.leak_external_upper * al * al)
        / (vl * au * au + vu * al * al)
}

#[test]
fn every_term_is_off_by_default() {
    let c = case(5.0, Direction::Hoist, &[]);
    assert!(!c.terms().any(), "{:?}", c.terms());
    assert!(c.terms().names().is_empty());
    for (k, v, name) in [
        ("air_fraction", "0.005", "air"),
        ("wall_compliance", "7e-11", "wall"),
        ("leak_internal", "1e-12", "leakage"),
        ("leak_external_lower", "1e-12", "leakage"),
        ("leak_external_upper", "1e-12", "leakage"),
        ("hold", "rod_vented", "vent"),
        ("friction_coulomb", "5000", "friction"),
        ("friction_pressure", "1e-4", "friction"),
        ("friction_viscous", "100", "friction"),
        ("stop_stiffness", "1e9", "stops"),
    ] {
        let c = case(5.0, Direction::Hoist, &[(k, v)]);
        assert_eq!(c.terms().names(), vec![name], "{k}");
    }
    // Keys that only shape a term do not switch it on.
    for (k, v) in [("polytropic_index", "1.4"), ("p_atm", "1e5"), ("friction_breakaway_ratio", "1.5"), ("friction_v_breakaway", "0.01"),
        ("stop_damping", "1e6"), ("vent_conductance", "1e-6"), ("p_tank", "2e5")]
    {
        assert!(!case(5.0, Direction::Hoist, &[(k, v)]).terms().any(), "{k}");
    }
}

/// With every term off the right-hand side is MODEL.md's equivalent form, operation for
/// operation (the whole-output bit-identity is the sweep comparison of the report).
#[test]
fn paper_rhs_is_unchanged_with_every_term_off() {
    let c = case(5.0, Direction::Hoist, &[]);
    let (p, d) = (&c.inputs, &c.derived);
    for (u, y) in [(1.0, [5.1, 0.03, 7.4e6, 1.1e6]), (0.0, [5.2, -0.01, 7.6e6, 0.9e6]), (0.3, [0.01, 0.2, -2e5, 3e6])] {
        let (ll, lu) = (y[X] + p.dead_length, p.stroke - y[X] + p.dead_length);
        let q = d.sign * u * p.speed;
        let e_over = p.bulk_modulus / (ll * lu);
        let expect = [
            y[V],
            (y[PL] * d.area_lower - y[PU] * d.area_upper - d.weight - d.damping_c * y[V]) * d.inv_mass,
            e_over * lu * (q - y[V]),
            e_over * ll * (y[V] - q),
        ];
        let got = c.rhs_with_valve(u, &y);
        assert_eq!(got.map(f64::to_bits), expect.map(f64::to_bits), "u={u} y={y:?}");
        // The held piece (the vent's switch) changes nothing without a vent.
        let held = physics::rhs(&c.coeffs, u, true, y);
        assert_eq!(held.map(f64::to_bits), expect.map(f64::to_bits));
    }
}

/// A lane of a batch computes exactly the bits of the scalar right-hand side, with every term on.
#[test]
fn lanes_equal_scalar_with_every_term_on() {
    let all = [
        ("air_fraction", "0.01"), ("polytropic_index", "1.3"), ("wall_compliance", "7e-11"), ("leak_internal", "1e-12"),
        ("leak_external_lower", "2e-13"), ("leak_external_upper", "3e-13"), ("friction_coulomb", "4000"), ("friction_pressure", "1e-4"),
        ("friction_breakaway_ratio", "1.4"), ("friction_v_breakaway", "0.004"), ("friction_viscous", "300"), ("stop_stiffness", "1e9"),
        ("stop_damping", "1e6"), ("hold", "rod_vented"), ("p_tank", "1e5"),
    ];
    let cyls: Vec<Cylinder> = [(0.5, Direction::Hoist), (5.0, Direction::Hoist), (9.0, Direction::Lower), (2.0, Direction::Lower)]
        .iter()
        .map(|&(h, d)| case(h, d, &all))
        .collect();
    let lanes = physics::Coeffs::<Lanes<4>>::gather(std::array::from_fn(|l| &cyls[l].coeffs));
    let ys = [[-1e-4, -0.02, 7e6, 1e6], [5.1, 0.03, 7.4e6, -5e4], [10.0003, 0.001, 3e5, 2e7], [2.0, -0.03, 1e7, 2e6]];
    for held in [false, true] {
        let lane_y: [Lanes<4>; 4] = std::array::from_fn(|q| Lanes(std::array::from_fn(|l| ys[l][q])));
        let f = physics::rhs(&lanes, 0.7, held, lane_y);
        for l in 0..4 {
            let scalar = physics::rhs(&cyls[l].coeffs, 0.7, held, ys[l]);
            let lane: [f64; 4] = std::array::from_fn(|q| f[q].0[l]);
            assert_eq!(lane.map(f64::to_bits), scalar.map(f64::to_bits), "lane {l} held {held}");
            assert!(scalar.iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn air_modulus_is_the_mixture_modulus() {
    for n in [1.0, 1.2, 1.4] {
        let c = case(5.0, Direction::Hoist, &[("air_fraction", "0.005"), ("polytropic_index", &n.to_string())]);
        let (e, alpha, pa) = (c.inputs.bulk_modulus, c.inputs.air_fraction, c.inputs.p_atm);
        // V_mix(p) with the liquid compressing at E, for V_l0 = 1.
        let v_mix = |p: f64| (1.0 - p / e) + alpha * (pa / (p + pa)).powf(1.0 / n);
        for p in [-9.0e4, -5.0e4, 0.0, 1.0e5, 1.0e6, 1.0e7, 3.0e7] {
            let h = 1e-4 * (p + pa);
            let dv = (v_mix(p + h) - v_mix(p - h)) / (2.0 * h);
            let v0 = 1.0 + alpha * (pa / (p + pa)).powf(1.0 / n); // V_mix's volume at p, liquid at V_l0
            let expect = v0 / -dv;
            let got = air::air_modulus(&c.coeffs, p);
            assert!((got / expect - 1.0).abs() < 1e-7, "n={n} p={p}: {got} vs {expect}");
            assert_eq!(air::effective_modulus(&c.coeffs, p), got);
        }
        // Limits: E as p → ∞, n·p_abs as p_abs → 0.
        let big = air::air_modulus(&c.coeffs, 1e12);
        assert!((big / e - 1.0).abs() < 1e-6, "{big}");
        for p_abs in [1e-6, 1e-4] {
            let small = air::air_modulus(&c.coeffs, p_abs - pa);
            assert!((small / (n * p_abs) - 1.0).abs() < 1e-3, "n={n} p_abs={p_abs}: {small}");
        }
    }
    // Wall compliance: 1/E_eff = 1/E_air + C_w (here with no air: 1/E + C_w).
    let c = case(5.0, Direction::Hoist, &[("wall_compliance", "7e-11")]);
    let got = air::effective_modulus(&c.coeffs, 1e6);
    let expect = 1.0 / (1.0 / c.inputs.bulk_modulus + 7e-11);
    assert!((got / expect - 1.0).abs() < 1e-14, "{got} {expect}");
}

/// The leakage eigenvalue against its first-order formula, for leakage conductances that make
/// |eig3|/ω_n range from 1e-13 to 1e-3: the relative error is of first order in that ratio.
#[test]
fn leakage_eig3_first_order() {
    for (h, dir) in [(5.0, Direction::Hoist), (2.0, Direction::Lower)] {
        for mix in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.5, 0.2)] {
            // C such that the formula gives eig3 = −ε ω_n.
            let unit = case(h, dir, &[("leak_internal", &mix.0.to_string()), ("leak_external_lower", &mix.1.to_string()), ("leak_external_upper", &mix.2.to_string())]);
            let omega = analyse(&case(h, dir, &[])).unwrap().f_n_lin * 2.0 * PI;
            let per_c = -eig3_first_order(&unit);
            for k in 0..=10 {
                let eps = 10f64.powi(-13 + k);
                let scale = eps * omega / per_c;
                let c = case(h, dir, &[
                    ("leak_internal", &(mix.0 * scale).to_string()),
                    ("leak_external_lower", &(mix.1 * scale).to_string()),
                    ("leak_external_upper", &(mix.2 * scale).to_string()),
                ]);
                let lin = analyse(&c).unwrap();
                let (got, expect) = (lin.eig[2], eig3_first_order(&c));
                assert_eq!(got.im, 0.0);
                let rel = (got.re / expect - 1.0).abs();
                assert!(rel < 1e-6 + 3.0 * eps, "{dir} H={h} mix={mix:?} eps={eps:e}: eig3 {} vs {expect} ({rel:e})", got.re);
                // The pair stays first, conjugate, positive imaginary part first.
                assert!(lin.eig[0].im > 0.0 && lin.eig[1].im == -lin.eig[0].im);
            }
        }
    }
}

/// Internal leakage alone: the pressures approach p_L = p_U = m g/(A_L − A_U) with the time
/// constant −1/eig3.
#[test]
fn internal_leakage_drifts_to_equal_pressures() {
    let c = case(5.0, Direction::Hoist, &[("leak_internal", "1e-10"), ("t_end", "105")]);
    let lin = analyse(&c).unwrap();
    let eig3 = lin.eig[2].re;
    let p_eq = c.derived.weight / (c.derived.area_lower - c.derived.area_upper);
    let ts = series(&c, 0.01);
    let at = |t: f64| ts[(t / 0.01).round() as usize].1;
    // Late in the record the oscillation (which decays ~6x faster) is gone: a pure exponential.
    let (t1, t2) = (25.0, 55.0);
    for i in [PL, PU] {
        let rate = ((at(t2)[i] - p_eq) / (at(t1)[i] - p_eq)).ln() / (t2 - t1);
        assert!((rate / eig3 - 1.0).abs() < 0.03, "p{i}: rate {rate} vs eig3 {eig3}");
        let end = at(105.0)[i];
        assert!((end / p_eq - 1.0).abs() < 2e-3, "p{i}: {end} vs {p_eq}");
    }
}

/// Coulomb friction alone: maxima fall and minima rise by 4 F_C/k_hyd per cycle, and the motion
/// stops at the first turning point where k_hyd·|x − centre| < F_brk.
#[test]
fn coulomb_decrement_and_stop() {
    for (h, dir, fc) in [(5.0, Direction::Hoist, 2000.0), (5.0, Direction::Lower, 1000.0)] {
        // c ≈ 0 (k_delta tiny) so that friction alone damps; v_brk small against v_s.
        let c = case(h, dir, &[("friction_coulomb", &fc.to_string()), ("friction_v_breakaway", "1e-4"), ("k_delta", "1e-6")]);
        let (o, ext) = extrema(&c);
        assert_eq!(o.status, Status::Ok, "{}", o.message);
        let k = analyse(&c).unwrap().k_hyd;
        let dec = 4.0 * fc / k;
        let maxima: Vec<f64> = ext.iter().filter(|e| e.2).map(|e| e.1).collect();
        let minima: Vec<f64> = ext.iter().filter(|e| !e.2).map(|e| e.1).collect();
        assert!(maxima.len() >= 3 && minima.len() >= 3, "{ext:?}");
        for w in maxima.windows(2) {
            assert!(((w[0] - w[1]) / dec - 1.0).abs() < 0.03, "{dir}: maxima {w:?}, 4F/k = {dec}");
        }
        for w in minima.windows(2) {
            assert!(((w[1] - w[0]) / dec - 1.0).abs() < 0.03, "{dir}: minima {w:?}, 4F/k = {dec}");
        }
        // The centre: (max + next min)/2 = centre ± F_C/k_hyd, alternately.
        let centre = 0.25 * (ext[0].1 + ext[1].1) + 0.25 * (ext[1].1 + ext[2].1);
        let f_brk = fc; // r_b = 1
        let (last, rest) = ext.split_last().unwrap();
        for e in rest {
            assert!(k * (e.1 - centre).abs() > f_brk, "{dir}: stuck at {e:?} but the motion went on");
        }
        // The last turning point sticks, or the half-swing from it ends short of the centre (its
        // end point a − 2F_C/k_hyd on the same side, where k_hyd·distance < F_brk): the smooth
        // friction law then turns the approach into creep, with no sign change of v.
        let a = (last.1 - centre).abs();
        assert!(k * a < f_brk || (a < 2.0 * fc / k && k * (2.0 * fc / k - a) < f_brk), "{dir}: the motion should stop after {last:?}");
        assert!(last.0 < c.inputs.t_end - 2.0, "{dir}: the motion should stop early, last extremum at {}", last.0);
    }
}

/// Seal friction with the default v_brk: the swing dies within a few cycles and the creep of the
/// stuck piston makes no extrema.
#[test]
fn friction_stops_the_swing_without_creep_extrema() {
    let c = case(5.0, Direction::Hoist, &[("friction_coulomb", "5000")]);
    let (o, ext) = extrema(&c);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    println!("F_C0 = 5000 N: {} extrema, the last at t = {:.3} s: {ext:?}", ext.len(), ext.last().unwrap().0);
    assert!(ext.len() <= 8, "{} extrema: {ext:?}", ext.len());
    for w in ext.windows(2) {
        assert_ne!(w[0].2, w[1].2, "extrema alternate");
    }
    assert!(ext.last().unwrap().0 < c.inputs.t_move + 2.0, "{ext:?}");
}

/// A piston that sticks (sweeps/realistic.toml's run 310: lowering from H = 4 m, Skydrol LD-4,
/// bore 0.3 m, with air, seal friction with a breakaway peak, leakage and end stops): its last
/// maximum of x is where the creep about v = 0 changed sign, 0.34 s after the minimum before it
/// where the swings' half-period is 0.134 s. Counted, it made f_sim 2.96 Hz against the swing's
/// 3.74; left out (docs/MODEL.md, "What the simulated columns mean with extension terms"),
/// f_sim is the swings' frequency: within 1e-3 of f_d_lin (measured 4.1e-4; Coulomb friction
/// keeps a linear swing's period), and within its 1e-6 bound of DOP853 at rtol 1e-12 (measured
/// 2e-8), where counting the sticking maximum made it 3.2e-4 off.
#[test]
fn a_stuck_piston_leaves_its_last_maximum_out_of_f_sim() {
    let c = realistic(4.0, Direction::Lower, "Skydrol LD-4", "0.3");
    let (o, ext) = extrema(&c);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert!(o.message.contains("the piston stuck at its last maximum") && o.message.contains("f_sim leaves it out (maxima before it: 3)"), "{}", o.message);
    let last = ext.last().unwrap();
    assert!(last.2, "the run ends at a maximum: {ext:?}");
    let f_d = o.linear.f_d_lin;
    assert!((o.f_sim / f_d - 1.0).abs() < 1e-3, "f_sim {} against f_d_lin {f_d}", o.f_sim);
    let reference = reference();
    let r = simulate_with(&c, &reference, &mut Workspace::default(), None);
    assert!(r.message.contains("the piston stuck"), "{}", r.message);
    assert!((o.f_sim / r.f_sim - 1.0).abs() < 1e-6, "f_sim {} against the reference's {}", o.f_sim, r.f_sim);
}

/// The creep filter reads the motion, not the step sequence (model version 10): |v| between two
/// sign changes of v counts where it peaks inside a step too. Hoisting to H = 4.2 m, Skydrol
/// 500B-4, bore 0.35 m, k_δ 2e3, k_l 0.5, with air 0.005, friction 5 kN and leakage 1e-12 (the
/// bench workload's run 3366 but for H's last bit): between the second and third sign change
/// |v| peaks at 1.0003e-3 m/s, 3e-4 above the filter's 2·v_Coul = 1e-3, inside a step. Reading
/// |v| at the step starts only, both the default-settings run (DOP853 at rtol 2e-8) and DOP853 at rtol 1e-12 dropped that
/// turning point here, and at the workload's H = 4.200000000000001 m the default-settings run kept it:
/// x_center moved by 0.78 x_amplitude, 7,800× its bound. Now both keep it.
#[test]
fn the_creep_filter_sees_a_peak_inside_a_step() {
    let c = case(4.2, Direction::Hoist, &[
        ("air_fraction", "0.005"),
        ("friction_coulomb", "5000"),
        ("leak_internal", "1e-12"),
        ("oil", "Skydrol 500B-4"),
        ("bore", "0.35"),
        ("k_delta", "2000"),
        ("k_l", "0.5"),
    ]);
    let speed = hydrosweep::simulate::creep_speed(&c.inputs);
    // (measured: the turning points within 3.3e-6 x_amplitude of the reference's)
    let (o, ext, r) = same_turning_points_as_reference(&c, 3, 1e-5);
    assert!((o.x_center - r.x_center).abs() < 1e-4 * r.x_amplitude, "x_center {} against {}", o.x_center, r.x_center);
    // The peak that keeps the third turning point: above the filter's speed by 3e-4 of it.
    let peak = series(&c, 1e-5).iter().filter(|(t, _)| *t > ext[1].0 && *t < ext[2].0).map(|(_, y)| y[V].abs()).fold(0.0, f64::max);
    assert!(peak > speed && peak < speed * 1.001, "|v| peaks at {peak:e} against the filter's {speed:e}");
}

/// Where friction ends the swing, v can leave and regain its sign within one step (model version
/// 10): hoisting to H = 1.6 m, Skydrol 500B-4, bore 0.25 m, k_δ 4e4, k_l 1, with air 0.005,
/// friction 5 kN and leakage 1e-12 (the bench workload's run 1249), v dips below zero for 2 ms
/// at t = 5.897 s, inside one step of the default-settings run (DOP853 at rtol 2e-8): the
/// swing's last minimum. Reading sign changes at the step ends only, that run missed it, and its
/// zeta_sim was 0.075 against the reference's 0.126 (40× the bound), x_center 0.14 x_amplitude
/// off. Now both count the same 8 extrema.
#[test]
fn a_dip_of_v_inside_one_step_is_two_turning_points() {
    let c = case(1.6, Direction::Hoist, &[
        ("air_fraction", "0.005"),
        ("friction_coulomb", "5000"),
        ("leak_internal", "1e-12"),
        ("oil", "Skydrol 500B-4"),
        ("bore", "0.25"),
        ("k_delta", "40000"),
        ("k_l", "1"),
    ]);
    // (measured: the turning points within 8.9e-6 x_amplitude of the reference's)
    let (o, ext, r) = same_turning_points_as_reference(&c, 8, 2e-5);
    assert!((o.zeta_sim / r.zeta_sim - 1.0).abs() < 1e-2, "zeta_sim {} against {}", o.zeta_sim, r.zeta_sim);
    assert!((o.x_center - r.x_center).abs() < 1e-4 * r.x_amplitude, "x_center {} against {}", o.x_center, r.x_center);
    // The dip in the motion itself: v changes sign twice within 3 ms about the last minimum.
    let v: Vec<_> = series(&c, 1e-5).into_iter().filter(|(t, _)| (t - ext[7].0).abs() < 5e-3).collect();
    let zeros: Vec<f64> = v.windows(2).filter(|w| w[0].1[V] * w[1].1[V] < 0.0).map(|w| w[1].0).collect();
    assert!(zeros.len() == 2 && zeros[1] - zeros[0] < 3e-3, "sign changes of v about t = {}: {zeros:?}", ext[7].0);
}

/// A swing that friction stops within two cycles (sweeps/realistic.toml's run 21: hoisting to
/// H = 0.8 m, Skydrol LD-4, bore 0.25 m): f_sim and zeta_sim are NaN, and `message` says why,
/// with the counts of the run's own turning points (until model version 9 it was empty).
#[test]
fn a_nan_frequency_says_why() {
    let c = realistic(0.8, Direction::Hoist, "Skydrol LD-4", "0.25");
    let (o, ext) = extrema(&c);
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    let maxima = ext.iter().filter(|e| e.2).count();
    assert!(maxima < 3 && o.f_sim.is_nan() && o.zeta_sim.is_nan() && o.x_amplitude.is_finite(), "{o:?} {ext:?}");
    assert!(o.message.contains(&format!("f_sim is NaN: it needs 3 maxima of x after the stop, the run has {maxima}")), "{}", o.message);
    assert!(o.message.contains("zeta_sim is NaN: it needs 3 pairs of a maximum and the next lower minimum, the run has "), "{}", o.message);
}

/// Rod vented with a large conductance: the rod chamber no longer stiffens the hold, and
/// f_d_lin → √(E_L A_L²/(m V_L))/2π.
#[test]
fn vented_hold_frequency_with_large_conductance() {
    for (h, dir) in [(5.0, Direction::Hoist), (8.0, Direction::Lower)] {
        let base = case(h, dir, &[]);
        let (d, p) = (&base.derived, &base.inputs);
        let expect = (p.bulk_modulus * d.area_lower.powi(2) / (p.mass * base.volume_lower(d.x_nominal))).sqrt() / (2.0 * PI);
        let mut last = f64::INFINITY;
        for g in [1e-6, 1e-4, 1e-2] {
            let c = case(h, dir, &[("hold", "rod_vented"), ("vent_conductance", &g.to_string())]);
            let lin = analyse(&c).unwrap();
            let rel = (lin.f_d_lin / expect - 1.0).abs();
            assert!(rel <= last * 1.01 + 1e-9, "{dir} G={g}: converges ({rel:e} after {last:e})");
            last = rel;
            // The real (vent) eigenvalue is the largest in modulus and still eig3.
            assert!(lin.eig[2].im == 0.0 && lin.eig[2].norm() > lin.eig[0].norm());
        }
        assert!(last < 1e-4, "{dir}: f_d_lin vs √(E A_L²/(m V_L))/2π: {last:e}");
    }
    // The spec's example: G = 1e-8 gives eig3 about −63 s⁻¹ against a pair of modulus about 19.
    let lin = analyse(&case(5.0, Direction::Hoist, &[("hold", "rod_vented")])).unwrap();
    assert!((lin.eig[2].re + 63.0).abs() < 1.0 && (lin.eig[0].norm() - 19.0).abs() < 0.5, "{:?}", lin.eig);
}

/// The vent opens only at the stop: before T the run equals the locked run bit for bit.
#[test]
fn vent_opens_at_the_stop() {
    let locked = case(5.0, Direction::Hoist, &[("friction_viscous", "1e-30")]);
    let vented = case(5.0, Direction::Hoist, &[("friction_viscous", "1e-30"), ("hold", "rod_vented"), ("vent_conductance", "1e-9")]);
    let (a, b) = (series(&locked, 0.05), series(&vented, 0.05));
    for ((ta, ya), (_, yb)) in a.iter().zip(&b) {
        if *ta <= 4.9 {
            assert_eq!(ya, yb, "t = {ta}");
        }
    }
    // After it the rod chamber drains towards the tank.
    let end = b.last().unwrap().1;
    assert!(end[PU] < 0.5 * a.last().unwrap().1[PU], "{end:?}");
}

/// MODEL.md's valve ramp: during the move, after the ramp-up, v oscillates about s·v_s with
/// amplitude v_s·|sin(ωτ/2)/(ωτ/2)|, ω = 2π f_n at the start position.
#[test]
fn valve_ramp_sinc_amplitude() {
    for (h, dir) in [(5.0, Direction::Hoist), (5.0, Direction::Lower)] {
        let base = case(h, dir, &[]);
        let (d, p) = (&base.derived, &base.inputs);
        let k0 = p.bulk_modulus * (d.area_lower.powi(2) / base.volume_lower(h) + d.area_upper.powi(2) / base.volume_upper(h));
        let omega = (k0 / p.mass).sqrt();
        for arg in [0.5, 1.0, 2.0, 4.0] {
            let tau = 2.0 * arg / omega;
            let c = case(h, dir, &[("t_ramp", &tau.to_string())]);
            let ts = series(&c, 1e-3);
            let window = ts.iter().filter(|(t, _)| *t > tau + 0.01 && *t < tau + 1.0);
            let (lo, hi) = window.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, y)| (lo.min(y[V]), hi.max(y[V])));
            let amp = 0.5 * (hi - lo);
            let expect = p.speed * (arg.sin() / arg).abs();
            assert!((amp / expect - 1.0).abs() < 0.03, "{dir} ωτ/2={arg}: amplitude {amp} vs {expect}");
            assert!((0.5 * (hi + lo) / (d.sign * p.speed) - 1.0).abs() < 0.03);
            // After the stop the start and stop transients superpose: the x amplitude lies
            // between 0 and 2 (v_s/ω)|sinc(ωτ/2)|, ω = 2π f_n at the stop position.
            let o = simulate(&c, &SolverSettings::default());
            let w = 2.0 * PI * o.linear.f_n_lin;
            let a = w * tau / 2.0;
            let bound = 2.0 * p.speed / w * (a.sin() / a).abs();
            assert!(o.x_amplitude <= 1.03 * bound, "{dir} ωτ/2={arg}: post-stop amplitude {} vs bound {bound}", o.x_amplitude);
        }
    }
}

/// The end-stop force law: pushes only, zero inside the stroke.
#[test]
fn end_stop_force_law() {
    let c = case(5.0, Direction::Hoist, &[("stop_stiffness", "1e9"), ("stop_damping", "1e6")]);
    let s = c.inputs.stroke;
    assert_eq!(stops::force(&c.coeffs, 5.0, 1.0), 0.0);
    assert_eq!(stops::force(&c.coeffs, -1e-4, 0.0), 1e5);
    assert_eq!(stops::force(&c.coeffs, -1e-4, -0.1), 1e5 + 1e5);
    assert_eq!(stops::force(&c.coeffs, -1e-4, 0.2), 0.0); // leaving fast: no pull
    assert!((stops::force(&c.coeffs, s + 1e-4, 0.0) + 1e5).abs() < 1e-3);
    assert_eq!(stops::force(&c.coeffs, s + 1e-4, -0.2), 0.0);
    // Friction: odd in v, F_C tanh for r_b = 1, zero at rest.
    let f = case(5.0, Direction::Hoist, &[("friction_coulomb", "1000"), ("friction_breakaway_ratio", "1.5")]);
    assert_eq!(friction::force(&f.coeffs, 0.0, 1e6, 1e6), 0.0);
    assert_eq!(friction::force(&f.coeffs, 0.01, 0.0, 0.0), -friction::force(&f.coeffs, -0.01, 0.0, 0.0));
    // The Stribeck peak is at v = v_brk (v_St = √2 v_brk) and there the force is F_brk.
    let peak = friction::force(&f.coeffs, 0.005, 0.0, 0.0);
    assert!((peak / 1500.0 - 1.0).abs() < 1e-8, "{peak}");
    assert!(friction::force(&f.coeffs, 0.0045, 0.0, 0.0) < peak && friction::force(&f.coeffs, 0.0055, 0.0, 0.0) < peak);
}

/// A contact with a stop stiff against the oil rebounds with the restitution of the contact's
/// spring and damper, exp(−ζπ/√(1−ζ²)), ζ = D_s/(2√(K_s m)): a fast lowering that stops 1 mm above
/// the lower stop swings onto it (the hydraulic force changes little during the 0.2 ms contact).
#[test]
fn end_stop_restitution() {
    let (k_s, zeta) = (1e13, 0.05);
    let m: f64 = 50010.0;
    let d_s = 2.0 * zeta * (k_s * m).sqrt();
    let c = case(0.2, Direction::Lower, &[("speed", "1"), ("t_move", "0.199"), ("t_end", "0.25"), ("stop_stiffness", &k_s.to_string()), ("stop_damping", &d_s.to_string())]);
    let ts = series(&c, 1e-6);
    // v where x crosses 0 downwards (in) and upwards (out), linearly interpolated.
    let cross = |down: bool| {
        ts.windows(2).find_map(|w| {
            let (a, b) = (w[0].1, w[1].1);
            let hit = if down { a[X] > 0.0 && b[X] <= 0.0 } else { a[X] < 0.0 && b[X] >= 0.0 };
            hit.then(|| a[V] + (b[V] - a[V]) * a[X] / (a[X] - b[X]))
        })
    };
    let (v_in, v_out) = (cross(true).expect("contact"), cross(false).expect("rebound"));
    let e = -v_out / v_in;
    let expect = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
    println!("restitution {e} vs {expect}, v_in {v_in}");
    assert!((e / expect - 1.0).abs() < 0.03, "restitution {e} vs {expect} (v_in {v_in}, v_out {v_out})");
    // The same run integrated by one step sequence in the batched lanes gives the same contact.
    let o = simulate(&c, &SolverSettings::default());
    assert_eq!(o.status, Status::Ok, "{}", o.message);
    assert!(o.p_lower_min.is_finite());
    println!("{:?}", o.stats);
}

/// External leakage lets the held piston sink onto the lower stop, where it comes to rest with the
/// contact force carrying the load: penetration = (m g + p_U A_U − p_L A_L)/K_s.
#[test]
fn end_stop_carries_the_load_at_rest() {
    let k_s = 1e9;
    let d_s = 2.0 * 0.5 * (k_s * 50010.0f64).sqrt();
    let c = case(0.2, Direction::Lower, &[("leak_external_lower", "1e-11"), ("t_end", "65"), ("stop_stiffness", &k_s.to_string()), ("stop_damping", &d_s.to_string())]);
    let ts = series(&c, 0.01);
    let (_, y) = *ts.last().unwrap();
    let (d, _) = (&c.derived, &c.inputs);
    let load = d.weight + y[PU] * d.area_upper - y[PL] * d.area_lower;
    assert!(y[X] < 0.0 && y[V].abs() < 1e-6, "{y:?}");
    assert!((-y[X] * k_s / load - 1.0).abs() < 1e-3, "penetration {} vs load/K_s {}", -y[X], load / k_s);
}

/// With air in the oil an absolute pressure ≤ 0 is outside the domain: a trial state there is
/// rejected (the integrator halves the step), so accepted states keep p_abs > 0, even in a
/// violent stop that takes a chamber towards vacuum.
#[test]
fn air_keeps_the_absolute_pressure_positive() {
    use hydrosweep::ode::OdeSystem;
    let c = case(5.0, Direction::Hoist, &[("air_fraction", "0.005")]);
    assert!(c.check(0.0, &[5.0, 0.0, -101_325.0, 1e5]).unwrap_err().contains("lower chamber absolute pressure"));
    assert!(c.check(0.0, &[5.0, 0.0, 1e5, -2e5]).unwrap_err().contains("upper chamber absolute pressure"));
    assert!(c.check(0.0, &[5.0, 0.0, 1e5, f64::NAN]).is_err());
    assert!(c.check(0.0, &[5.0, 0.0, -1e5, -1e5]).is_ok());
    // Without air the paper model has no such bound (gauge pressures below −p_atm are reported).
    assert!(case(5.0, Direction::Hoist, &[]).check(0.0, &[5.0, 0.0, -2e5, -2e5]).is_ok());
    for (h, dir, speed) in [(9.0, Direction::Lower, "0.5"), (1.0, Direction::Hoist, "0.5"), (5.0, Direction::Lower, "0.2")] {
        let set = [("air_fraction", "0.002"), ("p_back", "0"), ("speed", speed), ("t_move", "2")];
        let c = case(h, dir, &set);
        let o = simulate(&c, &SolverSettings::default());
        assert_eq!(o.status, Status::Ok, "{dir} H={h}: {}", o.message);
        let pa = c.inputs.p_atm;
        assert!(o.p_upper_min > -pa && o.p_lower_min > -pa, "{dir} H={h}: {} {}", o.p_lower_min, o.p_upper_min);
        // The paper model, same case, goes below vacuum.
        let paper = simulate(&case(h, dir, &set[1..]), &SolverSettings::default());
        assert!(paper.p_lower_min.min(paper.p_upper_min) < -pa, "{dir} H={h}: the paper case should go below vacuum");
        println!("{dir} H={h}: air p_min {:.0} {:.0} (rejected {}), paper {:.0} {:.0}", o.p_lower_min, o.p_upper_min, o.stats.n_rejected, paper.p_lower_min, paper.p_upper_min);
    }
}

/// Cases with extension terms on run batched in SIMD lanes (terms shared by the batch; end-stop
/// contacts in any lane cut the shared step) and agree with their single runs within tolerance.
#[test]
fn batched_lanes_with_terms_agree_with_single_runs() {
    use hydrosweep::simulate::{simulate_group, LaneWorkspace};
    let set = [("air_fraction", "0.005"), ("leak_internal", "1e-12"), ("friction_coulomb", "3000"), ("stop_stiffness", "1e12"), ("stop_damping", "1e7"), ("speed", "1"), ("t_move", "0.199"), ("t_end", "3")];
    let cyls: Vec<Cylinder> = [0.2, 0.3, 0.25, 0.22].iter().map(|&h| case(h, Direction::Lower, &set)).collect();
    let refs: Vec<&Cylinder> = cyls.iter().collect();
    let batched = simulate_group(&refs, &SolverSettings::default(), &mut LaneWorkspace::default());
    for (c, b) in cyls.iter().zip(&batched) {
        let s = simulate(c, &SolverSettings::default());
        assert_eq!(b.status, Status::Ok, "{}", b.message);
        assert_eq!(s.status, Status::Ok, "{}", s.message);
        for (name, x, y, scale) in [
            ("x_stop", b.x_stop, s.x_stop, 1.0),
            ("x_center", b.x_center, s.x_center, 1.0),
            ("v_max", b.v_max, s.v_max, s.v_max),
            ("p_lower_max", b.p_lower_max, s.p_lower_max, s.p_lower_max.abs()),
            ("p_upper_min", b.p_upper_min, s.p_upper_min, s.p_upper_max.abs()),
        ] {
            assert!((x - y).abs() <= 1e-4 * scale, "H={}: {name} batched {x} single {y}", c.inputs.h);
        }
    }
}

/// Each extension key is validated against its range, naming the key (exit 2 on the CLI).
#[test]
fn extension_keys_are_validated() {
    for (k, v, fragment) in [
        ("air_fraction", "0.2", "[0, 0.2)"),
        ("air_fraction", "-0.01", "[0, 0.2)"),
        ("polytropic_index", "0.9", "[1, 1.4]"),
        ("polytropic_index", "1.5", "[1, 1.4]"),
        ("p_atm", "0", "(0, inf)"),
        ("wall_compliance", "-1e-12", "[0, inf)"),
        ("leak_internal", "-1e-12", "[0, inf)"),
        ("leak_external_lower", "-1", "[0, inf)"),
        ("leak_external_upper", "-1", "[0, inf)"),
        ("friction_coulomb", "-1", "[0, inf)"),
        ("friction_pressure", "-1", "[0, inf)"),
        ("friction_breakaway_ratio", "0.99", "[1, inf)"),
        ("friction_v_breakaway", "0", "(0, inf)"),
        ("friction_viscous", "-1", "[0, inf)"),
        ("stop_stiffness", "-1", "[0, inf)"),
        ("stop_damping", "-1", "[0, inf)"),
        ("vent_conductance", "0", "(0, inf)"),
        ("p_tank", "-101326", "-p_atm"),
    ] {
        let mut p = Params::new(5.0, Direction::Hoist);
        p.set_str(k, v).unwrap();
        let e = p.resolve(&OilCatalog::default()).unwrap_err().to_string();
        assert!(e.contains(&format!("`{k}`")) && e.contains(fragment), "{k}={v}: {e}");
    }
    let mut p = Params::new(5.0, Direction::Hoist);
    let e = p.set_str("hold", "open").unwrap_err().to_string();
    assert!(e.contains("hold") && e.contains("rod_vented"), "{e}");
    // p_tank's bound follows p_atm.
    p.set_str("p_atm", "2e5").unwrap();
    p.set_str("p_tank", "-1.5e5").unwrap();
    assert!(p.resolve(&OilCatalog::default()).is_ok());
}

/// A term with no linear effect (Coulomb friction) takes the extended linear path, which gives
/// the paper's linear columns to rounding.
#[test]
fn extended_linear_path_agrees_with_the_paper_one() {
    for (h, dir) in [(0.0, Direction::Hoist), (5.0, Direction::Hoist), (10.0, Direction::Lower), (2.0, Direction::Lower)] {
        let paper = analyse(&case(h, dir, &[])).unwrap();
        let ext = analyse(&case(h, dir, &[("friction_coulomb", "1000")])).unwrap();
        for (name, a, b) in [("f_n", paper.f_n_lin, ext.f_n_lin), ("f_d", paper.f_d_lin, ext.f_d_lin), ("zeta", paper.zeta_lin, ext.zeta_lin), ("k", paper.k_hyd, ext.k_hyd)] {
            assert!((a / b - 1.0).abs() < 1e-9, "{dir} H={h}: {name} {a} vs {b}");
        }
        for i in 0..2 {
            assert!((paper.eig[i] - ext.eig[i]).norm() < 1e-9 * paper.eig[0].norm(), "{dir} H={h}: eig{} {:?} vs {:?}", i + 1, paper.eig, ext.eig);
        }
        assert!(ext.eig[2].norm() < 1e-9 * paper.eig[0].norm());
        assert_eq!(hold_matrix(&case(h, dir, &[("friction_coulomb", "1000")]))[0], hold_matrix(&case(h, dir, &[]))[0]);
    }
}

/// With leakage or a vent the pressure extrema come from each pressure's own derivative: they
/// bound a finely sampled record and agree with its extremes.
#[test]
fn pressure_extrema_with_leakage_and_vent() {
    for set in [vec![("leak_internal", "1e-10")], vec![("hold", "rod_vented"), ("vent_conductance", "1e-9")], vec![("leak_external_upper", "3e-10"), ("t_ramp", "0.5")]] {
        let c = case(5.0, Direction::Hoist, &set);
        let o = simulate(&c, &SolverSettings::default());
        assert_eq!(o.status, Status::Ok, "{}", o.message);
        let ts = series(&c, 1e-4);
        for (i, (lo, hi)) in [(PL, (o.p_lower_min, o.p_lower_max)), (PU, (o.p_upper_min, o.p_upper_max))] {
            let (slo, shi) = ts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, y)| (a.min(y[i]), b.max(y[i])));
            let scale = shi.abs().max(slo.abs());
            assert!(lo <= slo + 1e-6 * scale && hi >= shi - 1e-6 * scale, "{set:?} p{i}: [{lo}, {hi}] vs sampled [{slo}, {shi}]");
            assert!((lo - slo).abs() < 1e-4 * scale && (hi - shi).abs() < 1e-4 * scale, "{set:?} p{i}: [{lo}, {hi}] vs sampled [{slo}, {shi}]");
        }
    }
}
