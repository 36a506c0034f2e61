//! Whole transients: the paper's cases, the simulated frequency against the linear prediction,
//! the post-stop metrics.

use hydrosweep::simulate::{simulate_with, Sampler, Workspace};
use hydrosweep::model::{Cylinder, Direction, OilCatalog, Params, BUILTIN_OILS};
use hydrosweep::{simulate, RunOutput, SolverSettings, Status};

/// The run, plus the state at the stop t = T (a sampler with step T samples 0, T, 2T, ...).
fn simulate_and_state_at_stop(c: &Cylinder) -> (RunOutput, [f64; 4]) {
    let t_move = c.inputs.t_move;
    let mut at_stop = [f64::NAN; 4];
    let mut sink = |t: f64, y: &[f64; 4]| {
        if t == t_move {
            at_stop = *y;
        }
    };
    let o = simulate_with(c, &SolverSettings::default(), &mut Workspace::default(), Some(Sampler { dt: t_move, sink: &mut sink }));
    assert!(at_stop[0].is_finite(), "no sample at t = T");
    (o, at_stop)
}

fn paper_cases() -> Vec<(Direction, f64)> {
    vec![
        (Direction::Hoist, 0.0),
        (Direction::Hoist, 5.0),
        (Direction::Hoist, 8.0),
        (Direction::Lower, 10.0),
        (Direction::Lower, 5.0),
        (Direction::Lower, 2.0),
    ]
}

#[test]
fn paper_cases_for_three_oils() {
    let oils = OilCatalog::default();
    for (dir, h) in paper_cases() {
        for (oil, ..) in BUILTIN_OILS {
            let mut p = Params::new(h, dir);
            p.oil = oil.into();
            let c = p.resolve(&oils).unwrap();
            let (o, stop) = simulate_and_state_at_stop(&c);
            let what = format!("{dir} H={h} {oil}");
            assert_eq!(o.status, Status::Ok, "{what}: {}", o.message);
            for (name, v) in [
                ("x_stop", o.x_stop),
                ("f_sim", o.f_sim),
                ("zeta_sim", o.zeta_sim),
                ("x_amplitude", o.x_amplitude),
                ("x_center", o.x_center),
                ("position_error", o.position_error),
                ("v_max", o.v_max),
                ("p_lower_max", o.p_lower_max),
                ("p_lower_min", o.p_lower_min),
                ("p_upper_max", o.p_upper_max),
                ("p_upper_min", o.p_upper_min),
                ("f_d_lin", o.linear.f_d_lin),
            ] {
                assert!(v.is_finite(), "{what}: {name} = {v}");
            }
            // The hold oscillation is only weakly nonlinear (a swing of mm on oil columns of m):
            // measured |f_sim/f_d_lin − 1| ≤ 6e-6 on these cases (5.2e-6 on the bench workload);
            // 1e-4 leaves a 15× margin and still catches a wrong pairing or period count (a
            // missed maximum in ~55 periods is 2e-2).
            let r = (o.f_sim / o.linear.f_d_lin - 1.0).abs();
            assert!(r < 1e-4, "{what}: f_sim {} vs f_d_lin {} ({r:e})", o.f_sim, o.linear.f_d_lin);
            // The measured decay is the linear damping ratio: measured ratio 1 + (0.8..9.7)e-5;
            // 1e-2 is the accuracy bound of zeta_sim itself (MODEL.md, solver defaults).
            let rz = (o.zeta_sim / o.linear.zeta_lin - 1.0).abs();
            assert!(rz < 1e-2, "{what}: zeta_sim {} zeta_lin {} ({rz:e})", o.zeta_sim, o.linear.zeta_lin);
            // The stop happens near the nominal position, and the hold centres on it: measured
            // |position_error| ≤ 3.9 µm, at most 0.34 % of the swing; the bound is 1 % of the
            // swing (3× margin; 1 mm, the old bound, was 40–100 % of it).
            assert!((o.x_stop - c.derived.x_nominal).abs() < 0.01, "{what}");
            assert!(o.position_error.abs() < 1e-2 * o.x_amplitude, "{what}: position_error {} vs x_amplitude {}", o.position_error, o.x_amplitude);
            // The swing is the energy the hold has at the stop: with the valve closed the system
            // is a spring of angular frequency ω = 2π f_d_lin, so the swing is
            // √((v(T)/ω)² + (x(T) − x_center)²). Measured within 3.8e-4. The bound 2e-3 covers the
            // decay before the first extrema (about 2πζ ≤ 6e-4) and the stiffness change over the
            // swing (A/(x + L0) ≤ 5e-3, entering the period-averaged spring at second order),
            // with a 5× margin over the measured worst case.
            let omega = 2.0 * std::f64::consts::PI * o.linear.f_d_lin;
            let swing = ((stop[1] / omega).powi(2) + (stop[0] - o.x_center).powi(2)).sqrt();
            assert!((o.x_amplitude / swing - 1.0).abs() < 2e-3, "{what}: x_amplitude {} vs the energy at the stop {swing}", o.x_amplitude);
            // Pressure extremes span at least the hold's swing. With the valve closed Eq. 2-3 give
            // dp_L = −E dx/(x + L0) and dp_U = E dx/(S − x + L0) exactly, so over the post-stop
            // range of x (width 2·x_amplitude around x_center) each chamber swings by E·ln of the
            // volume ratio. Slack: 1e-4 of the chamber's largest |p|, the documented accuracy of
            // the extremes. Measured: equal to within 5e-7 where the hold holds the extremes.
            let (e, l0, s) = (c.inputs.bulk_modulus, c.inputs.dead_length, c.inputs.stroke);
            let (x_hi, x_lo) = (o.x_center + o.x_amplitude, o.x_center - o.x_amplitude);
            let hold_l = e * ((x_hi + l0) / (x_lo + l0)).ln();
            let hold_u = e * ((s - x_lo + l0) / (s - x_hi + l0)).ln();
            let scale_l = o.p_lower_max.abs().max(o.p_lower_min.abs());
            let scale_u = o.p_upper_max.abs().max(o.p_upper_min.abs());
            assert!(o.p_lower_max - o.p_lower_min >= hold_l - 1e-4 * scale_l, "{what}: p_lower range {} < hold swing {hold_l}", o.p_lower_max - o.p_lower_min);
            assert!(o.p_upper_max - o.p_upper_min >= hold_u - 1e-4 * scale_u, "{what}: p_upper range {} < hold swing {hold_u}", o.p_upper_max - o.p_upper_min);
            // The record starts in static equilibrium, which the extremes include.
            let p_l0 = (c.inputs.mass * c.inputs.g + c.inputs.p_back * c.derived.area_upper) / c.derived.area_lower;
            assert!(o.p_lower_min <= p_l0 && p_l0 <= o.p_lower_max, "{what}");
            assert!(o.p_upper_min <= c.inputs.p_back && c.inputs.p_back <= o.p_upper_max, "{what}");
            // Starting the move is a velocity step into the oil spring: v overshoots to 2·v_s
            // (undamped, constant stiffness). Leaving a bottom (k ∝ 1/(x + L0) falls fast) adds
            // up to 22 %: measured 1.999–2.430·v_s. Bounds [1.99, 2.5]·v_s (damping takes < 1 %).
            assert!(o.v_max > 1.99 * c.inputs.speed && o.v_max < 2.5 * c.inputs.speed, "{what}: v_max {} = {}·v_s", o.v_max, o.v_max / c.inputs.speed);
            assert_eq!(o.cavitation, o.p_lower_min.min(o.p_upper_min) < c.inputs.p_cav);
            assert!(o.stats.n_steps > 0 && o.stats.n_rhs > o.stats.n_steps);
        }
    }
}

#[test]
fn simulated_frequency_tracks_linear_prediction_across_designs() {
    let oils = OilCatalog::default();
    for (h, bore, rod, mass, e) in [
        (1.0, 0.25, 0.12, 2.0e4, 1.0e9),
        (4.0, 0.4, 0.3, 8.0e4, 1.6e9),
        (7.0, 0.35, 0.2, 5.0e4, 0.8e9),
    ] {
        let mut p = Params::new(h, Direction::Hoist);
        p.bore = bore;
        p.rod = rod;
        p.mass = mass;
        p.bulk_modulus = Some(e);
        let c = p.resolve(&oils).unwrap();
        let o = simulate(&c, &SolverSettings::default());
        // Measured ≤ 2.4e-7 on these designs; 1e-4 as for the paper cases.
        assert!((o.f_sim / o.linear.f_d_lin - 1.0).abs() < 1e-4, "H={h}: {} vs {}", o.f_sim, o.linear.f_d_lin);
        assert!((o.zeta_sim / o.linear.zeta_lin - 1.0).abs() < 1e-2, "H={h}: zeta {} vs {}", o.zeta_sim, o.linear.zeta_lin);
    }
}

#[test]
fn heavy_damping_settles_and_decays_at_the_linear_rate() {
    // A viscous oil and long tight piston: ζ ≈ 0.05. The oscillation dies out in the record,
    // t_settle is finite, and the measured decay matches ζ_lin.
    let mut p = Params::new(5.0, Direction::Hoist);
    p.viscosity_cst = Some(2500.0);
    p.k_delta = 4.0e4;
    p.k_l = 1.5;
    let c = p.resolve(&OilCatalog::default()).unwrap();
    let o = simulate(&c, &SolverSettings::default());
    assert_eq!(o.status, Status::Ok);
    assert!(o.linear.zeta_lin > 0.01, "{}", o.linear.zeta_lin);
    // Measured ratio 1 + 1e-5 (ζ = 0.05); 1e-2 is zeta_sim's accuracy bound.
    assert!((o.zeta_sim / o.linear.zeta_lin - 1.0).abs() < 1e-2, "zeta_sim {} vs {}", o.zeta_sim, o.linear.zeta_lin);
    assert!(o.t_settle.is_finite() && o.t_settle > 0.0 && o.t_settle < 10.0, "t_settle {}", o.t_settle);
    // Time to decay to 5 % of the first swing: ln(20)/(ζ ω_n), within one period.
    let omega = 2.0 * std::f64::consts::PI * o.linear.f_n_lin;
    let expected = (20.0f64).ln() / (o.linear.zeta_lin * omega);
    assert!((o.t_settle - expected).abs() < 1.0 / o.linear.f_d_lin, "t_settle {} vs {expected}", o.t_settle);
}

#[test]
fn ramped_valve_reduces_the_swing() {
    let oils = OilCatalog::default();
    let step = simulate(&Params::new(5.0, Direction::Hoist).resolve(&oils).unwrap(), &SolverSettings::default());
    let mut p = Params::new(5.0, Direction::Hoist);
    p.t_ramp = 1.0;
    let ramp = simulate(&p.resolve(&oils).unwrap(), &SolverSettings::default());
    assert_eq!(ramp.status, Status::Ok);
    // A ramp of several periods removes most of the excitation.
    assert!(ramp.x_amplitude < 0.2 * step.x_amplitude, "{} vs {}", ramp.x_amplitude, step.x_amplitude);
}

#[test]
fn chamber_volume_reaching_zero_fails_the_run() {
    // A fast hoist that stops 1 cm below the top on a very soft oil (E = 1 MPa) overshoots by
    // about v_s/ω ≈ 2 cm: the upper chamber is squeezed to nothing. The run fails with a reason;
    // it does not panic and its metrics are NaN.
    let mut p = Params::new(9.0, Direction::Hoist);
    p.speed = 0.198;
    p.dead_length = 1e-3;
    p.bulk_modulus = Some(1e6);
    let c = p.resolve(&OilCatalog::default()).unwrap();
    let o = simulate(&c, &SolverSettings::default());
    assert_eq!(o.status, Status::Failed);
    assert!(o.message.contains("upper chamber volume"), "{}", o.message);
    assert!(o.f_sim.is_nan() && o.x_amplitude.is_nan());
    assert!(o.stats.n_steps > 0);
}

#[test]
fn x_center_is_accurate_against_the_swing() {
    // x_center sits near x ≈ 5 m while the swing is 1–2.5 mm, so a bound relative to x (1e-4,
    // as in tests/accuracy.rs: 0.5 mm) allows 20–35 % of the swing. Measure it against the swing
    // instead, as the pressures are measured against their range: the single and the batched
    // path against the reference solution (rtol 1e-12), on every 97th bench case. Measured
    // 2.2e-7 of the swing; the bound 1e-4 is the accuracy bound of x_amplitude (MODEL.md).
    use hydrosweep::bench::workload_cases;
    use hydrosweep::simulate::{simulate_group, LaneWorkspace, LANES};
    let all = workload_cases(None);
    let s = SolverSettings::default();
    let reference = SolverSettings::reference(s.method);
    let refs: Vec<&Cylinder> = all.iter().collect();
    let mut ws = LaneWorkspace::default();
    let (mut worst_single, mut worst_batched) = (0.0f64, 0.0f64);
    for k in (0..all.len()).step_by(97) {
        let truth = simulate(&all[k], &reference);
        let single = simulate(&all[k], &s);
        assert_eq!(truth.status, Status::Ok);
        let err = |o: &RunOutput| (o.x_center - truth.x_center).abs() / truth.x_amplitude;
        worst_single = worst_single.max(err(&single));
        // The batch of LANES consecutive cases that holds k in a sweep (all share one schedule).
        let first = k / LANES * LANES;
        let batch = simulate_group(&refs[first..first + LANES], &s, &mut ws);
        worst_batched = worst_batched.max(err(&batch[k - first]));
    }
    println!("x_center error / x_amplitude: single {worst_single:e}, batched {worst_batched:e}");
    assert!(worst_single <= 1e-4 && worst_batched <= 1e-4, "single {worst_single:e}, batched {worst_batched:e}");
}
