//! The model: defaults, derived quantities, static equilibrium, validation.

use hydrosweep::error::ParamError;
use hydrosweep::ode::{integrate, Dopri5, OdeSystem, Options};
use hydrosweep::model::{Cylinder, Direction, Oil, OilCatalog, Params, Value, ValvePiece, N_STATE};
use std::f64::consts::PI;

fn cyl(h: f64, d: Direction) -> Cylinder {
    Params::new(h, d).resolve(&OilCatalog::default()).unwrap()
}

#[test]
fn derived_quantities_follow_model_md() {
    let c = cyl(5.0, Direction::Hoist);
    let (p, d) = (&c.inputs, &c.derived);
    assert_eq!(d.area_lower, PI * 0.3 * 0.3 / 4.0);
    assert!((d.area_upper / (PI * (0.3f64 * 0.3 - 0.2 * 0.2) / 4.0) - 1.0).abs() < 1e-15);
    // Eq. (13): c = π ρ ν k_δ k_l D with ν in m²/s.
    let c13 = PI * 844.4 * 15.9869e-6 * 2.0e4 * 1.0 * 0.3;
    assert!((d.damping_c / c13 - 1.0).abs() < 1e-14);
    assert!((d.r_b_lower * d.area_lower.powi(2) / d.damping_c - 1.0).abs() < 1e-14);
    assert!((d.r_b_upper * d.area_upper.powi(2) / d.damping_c - 1.0).abs() < 1e-14);
    assert!((d.x_nominal - (5.0 + 2.0 / 60.0 * 5.0)).abs() < 1e-14);
    assert_eq!(p.bulk_modulus, 1_266_530_000.0);
    let l = cyl(5.0, Direction::Lower);
    assert!((l.derived.x_nominal - (5.0 - 2.0 / 60.0 * 5.0)).abs() < 1e-14);
}

#[test]
fn initial_state_is_static_equilibrium() {
    for (h, dir) in [(0.0, Direction::Hoist), (2.5, Direction::Hoist), (10.0, Direction::Lower)] {
        let c = cyl(h, dir);
        let y = c.initial_state();
        let f = c.rhs_with_valve(0.0, &y);
        // Net force = 0 up to rounding of the p·A products (≈ 1e-16 of m g).
        assert!(f[1].abs() < 1e-12 * c.inputs.g, "accel {}", f[1]);
        assert_eq!(f[0], 0.0);
        assert_eq!(f[2], 0.0);
        assert_eq!(f[3], 0.0);
    }
}

/// The cylinder with the valve held closed.
struct Closed(Cylinder);
impl OdeSystem<N_STATE> for Closed {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), _t: f64, y: &[f64; 4]) -> [f64; 4] {
        self.0.rhs_with_valve(0.0, y)
    }
}

#[test]
fn static_equilibrium_stays_at_rest() {
    let c = cyl(3.0, Direction::Hoist);
    let y0 = c.initial_state();
    let opts = Options { rtol: 1e-10, atol: [1e-12, 1e-12, 1e-3, 1e-3], max_steps: 100_000, h_max: f64::INFINITY };
    let (end, _stats) = integrate::<_, Dopri5<4>, _, 4>(&Closed(c.clone()), y0, &[0.0, 20.0], &opts, &mut |_| Ok(()));
    let y = end.unwrap();
    assert!((y[0] - y0[0]).abs() < 1e-12, "x drifted by {}", y[0] - y0[0]);
    assert!(y[1].abs() < 1e-12);
    assert!((y[2] / y0[2] - 1.0).abs() < 1e-12 && (y[3] / y0[3] - 1.0).abs() < 1e-12);
}

#[test]
fn valve_command_and_breakpoints() {
    let mut p = Params::new(5.0, Direction::Hoist);
    p.t_ramp = 0.5;
    let c = p.resolve(&OilCatalog::default()).unwrap();
    assert_eq!(c.valve(0.25), 0.5);
    assert_eq!(c.valve(2.0), 1.0);
    assert_eq!(c.valve(4.75), 0.5);
    assert_eq!(c.valve(5.0), 0.0);
    let (bp, n) = c.breakpoints();
    assert_eq!(&bp[..n], &[0.0, 0.5, 4.5, 5.0, 15.0]);
    // The piece ending at T uses the left limit: u(T−) = 0 on the ramp, u = 1 before the ramp.
    let ramp: ValvePiece = c.valve_piece(4.5, 5.0);
    assert!((ramp.at(4.5) - 1.0).abs() < 1e-15 && ramp.at(5.0).abs() < 1e-15);
    let step = cyl(5.0, Direction::Hoist);
    let (bp, n) = step.breakpoints();
    assert_eq!(&bp[..n], &[0.0, 5.0, 15.0]);
    assert_eq!(step.valve_piece(0.0, 5.0).at(5.0), 1.0);
    // x_nom with a ramp: H + s v_s (T − τ) (the ramps lose τ/2 each).
    assert!((c.derived.x_nominal - (5.0 + 2.0 / 60.0 * 4.5)).abs() < 1e-14);
}

#[test]
fn unknown_key_suggests_the_nearest() {
    let mut p = Params::default();
    let e = p.set("bore_d", Value::Num(0.3)).unwrap_err();
    assert!(matches!(&e, ParamError::UnknownKey { suggestion: Some(s), .. } if s == "bore"), "{e}");
    let e = p.set_str("viscosity", "10").unwrap_err();
    assert!(e.to_string().contains("viscosity_cst"), "{e}");
}

#[test]
fn every_key_can_be_overridden() {
    for k in hydrosweep::model::KEYS {
        let mut p = Params::new(5.0, Direction::Hoist);
        let v = match k.kind {
            hydrosweep::model::KeyKind::Number => "1.5",
            hydrosweep::model::KeyKind::Direction => "lower",
            hydrosweep::model::KeyKind::Oil => "Skydrol LD-4",
            hydrosweep::model::KeyKind::Hold => "rod_vented",
        };
        p.set_str(k.key, v).unwrap();
        assert_ne!(p, Params::new(5.0, Direction::Hoist), "key {} had no effect", k.key);
    }
}

#[test]
fn custom_oil_by_name() {
    let mut oils = OilCatalog::default();
    oils.define(Oil { name: "HFC".into(), density: 1080.0, viscosity_cst: 40.0, bulk_modulus: 3.0e9 }).unwrap();
    let mut p = Params::new(5.0, Direction::Hoist);
    p.oil = "HFC".into();
    let c = p.resolve(&oils).unwrap();
    assert_eq!(c.inputs.bulk_modulus, 3.0e9);
    assert_eq!(c.inputs.density, 1080.0);
    let e = oils.define(Oil { name: "bad".into(), density: -1.0, viscosity_cst: 1.0, bulk_modulus: 1.0 }).unwrap_err();
    assert!(e.to_string().contains("density"));
}

/// Each invalid input of issue #2, the key the error must name, and a fragment of the message.
#[test]
fn validation_names_the_parameter() {
    let cases: Vec<(&str, Vec<(&str, &str)>, &str, &str)> = vec![
        ("H above stroke", vec![("H", "10.5")], "H", "[0, stroke = 10]"),
        ("H below zero", vec![("H", "-0.1")], "H", "[0, stroke"),
        ("rod >= bore", vec![("rod", "0.3")], "rod", "bore"),
        ("stop outside stroke", vec![("H", "9.9")], "H", "x_nominal"),
        ("t_ramp > t_move/2", vec![("t_ramp", "2.6")], "t_ramp", "t_move/2"),
        ("t_end <= t_move", vec![("t_end", "5")], "t_end", "t_move"),
        ("mass <= 0", vec![("mass", "0")], "mass", "positive"),
        ("stroke <= 0", vec![("stroke", "-1")], "stroke", "positive"),
        ("bore <= 0", vec![("bore", "0")], "bore", "positive"),
        ("speed <= 0", vec![("speed", "0")], "speed", "positive"),
        ("bulk modulus <= 0", vec![("bulk_modulus", "-1e9")], "bulk_modulus", "positive"),
        ("viscosity <= 0", vec![("viscosity_cst", "0")], "viscosity_cst", "positive"),
        ("density <= 0", vec![("density", "0")], "density", "positive"),
        ("dead length <= 0", vec![("dead_length", "0")], "dead_length", "positive"),
        ("unknown oil", vec![("oil", "Castrol")], "oil", "ISO VG32"),
    ];
    for (what, sets, key, fragment) in cases {
        let mut p = Params::new(5.0, Direction::Hoist);
        for (k, v) in sets {
            p.set_str(k, v).unwrap();
        }
        let e = p.resolve(&OilCatalog::default()).unwrap_err();
        assert_eq!(e.key(), key, "{what}: {e}");
        let msg = e.to_string();
        assert!(msg.contains(&format!("`{key}`")) && msg.contains(fragment), "{what}: {msg}");
    }
    // NaN and infinity are refused when set.
    for bad in ["NaN", "inf", "-inf"] {
        let e = Params::default().set_str("mass", bad).unwrap_err();
        assert!(matches!(e, ParamError::NonFinite { .. }) && e.to_string().contains("`mass`"), "{e}");
    }
    let e = Params::default().set_str("direction", "sideways").unwrap_err();
    assert!(e.to_string().contains("hoist"), "{e}");
    let e = Params::default().resolve(&OilCatalog::default()).unwrap_err();
    assert_eq!(e.key(), "H");
}
