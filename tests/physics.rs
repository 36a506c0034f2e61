//! Whole transients: the paper's cases, the simulated frequency against the linear prediction,
//! the post-stop metrics.

use hydrosweep::model::{Direction, OilCatalog, Params, BUILTIN_OILS};
use hydrosweep::{simulate, SolverSettings, Status};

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
            let o = simulate(&c, &SolverSettings::default());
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
            // The hold oscillation is only weakly nonlinear: f_sim within 0.5 % of f_d_lin.
            let r = (o.f_sim / o.linear.f_d_lin - 1.0).abs();
            assert!(r < 5e-3, "{what}: f_sim {} vs f_d_lin {} ({r:e})", o.f_sim, o.linear.f_d_lin);
            // The decay measured from the record agrees with the linear damping ratio in order
            // of magnitude (it is ~1e-4 and the record shows well under 1 % decay).
            assert!(o.zeta_sim > 0.2 * o.linear.zeta_lin && o.zeta_sim < 5.0 * o.linear.zeta_lin, "{what}: zeta_sim {} zeta_lin {}", o.zeta_sim, o.linear.zeta_lin);
            // The stop happens near the nominal position, and the hold centres on it to within
            // the oil's compression (far below a millimetre).
            assert!((o.x_stop - c.derived.x_nominal).abs() < 0.01, "{what}");
            assert!(o.position_error.abs() < 1e-3, "{what}: {}", o.position_error);
            // Starting the move excites the same spring: |v| overshoots the commanded speed.
            assert!(o.v_max > c.inputs.speed && o.v_max < 3.0 * c.inputs.speed, "{what}: v_max {}", o.v_max);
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
        assert!((o.f_sim / o.linear.f_d_lin - 1.0).abs() < 5e-3, "H={h}: {} vs {}", o.f_sim, o.linear.f_d_lin);
    }
}

#[test]
fn heavy_damping_settles_and_decays_at_the_linear_rate() {
    // A viscous oil and long tight piston: ζ ≈ 0.02. The oscillation dies out in the record,
    // t_settle is finite, and the measured decay matches ζ_lin.
    let mut p = Params::new(5.0, Direction::Hoist);
    p.viscosity_cst = Some(2500.0);
    p.k_delta = 4.0e4;
    p.k_l = 1.5;
    let c = p.resolve(&OilCatalog::default()).unwrap();
    let o = simulate(&c, &SolverSettings::default());
    assert_eq!(o.status, Status::Ok);
    assert!(o.linear.zeta_lin > 0.01, "{}", o.linear.zeta_lin);
    assert!((o.zeta_sim / o.linear.zeta_lin - 1.0).abs() < 0.05, "zeta_sim {} vs {}", o.zeta_sim, o.linear.zeta_lin);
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
