//! The exact elasticities of the linear columns (`analyze::exact`, dual numbers through
//! `model::linear::hold_system` and the characteristic polynomial of A) against central
//! differences of the output columns themselves (`linear::analyse`, faer's eigenvalues), with
//! every extension term of docs/MODEL.md on, one at a time and all together; and, for the paper
//! model, against the paper's closed form (MODEL.md) written out independently here.

use hydrosweep::analyze::exact::{exact_elasticity, EXACT_OUTPUTS};
use hydrosweep::model::linear::analyse;
use hydrosweep::model::physics::{Dual, Real};
use hydrosweep::model::{Cylinder, Direction, KeyValue, OilCatalog, Params};
use std::f64::consts::PI;

fn try_case(h: f64, dir: Direction, set: &[(&str, String)]) -> Option<Cylinder> {
    let mut p = Params::new(h, dir);
    for (k, v) in set {
        p.set_str(k, v).unwrap_or_else(|e| panic!("{k} = {v}: {e}"));
    }
    p.resolve(&OilCatalog::default()).ok()
}

fn case(h: f64, dir: Direction, set: &[(&str, String)]) -> Cylinder {
    try_case(h, dir, set).unwrap_or_else(|| panic!("H = {h} {dir:?} {set:?} is not a valid case"))
}

fn num(c: &Cylinder, key: &str) -> f64 {
    match c.inputs.get(key) {
        Some(KeyValue::Num(x)) => x,
        _ => panic!("{key} is not numeric"),
    }
}

fn columns(c: &Cylinder) -> [f64; 4] {
    let l = analyse(c).unwrap();
    [l.k_hyd, l.f_n_lin, l.f_d_lin, l.zeta_lin]
}

/// The central-difference elasticity D(h) = (y(θ(1+h)) − y(θ(1−h)))/(2 h y(θ)) of each linear
/// column, extrapolated (Richardson, h and h/2);
/// `None` where θ(1 ± h) is outside the key's range (polytropic_index = 1).
fn central(h0: f64, dir: Direction, set: &[(&str, String)], key: &str, h: f64) -> Option<[f64; 4]> {
    let base = case(h0, dir, set);
    let theta = num(&base, key);
    let at = |t: f64| {
        let mut s: Vec<(&str, String)> = set.iter().filter(|(k, _)| *k != key).cloned().collect();
        let hh = if key == "H" { t } else { h0 };
        if key != "H" {
            s.push((key, format!("{t:?}")));
        }
        try_case(hh, dir, &s).map(|c| columns(&c))
    };
    let y = columns(&base);
    let d = |h: f64| -> Option<[f64; 4]> {
        let (p, m) = (at(theta * (1.0 + h))?, at(theta * (1.0 - h))?);
        Some(std::array::from_fn(|i| (p[i] - m[i]) / (2.0 * h * y[i])))
    };
    // Richardson: (4 D(h/2) − D(h))/3 cancels the h² term.
    let (d1, d2) = (d(h)?, d(h / 2.0)?);
    Some(std::array::from_fn(|i| (4.0 * d2[i] - d1[i]) / 3.0))
}

/// Every numeric input the hold depends on, and the non-smooth ones it does not.
const FACTORS: [&str; 29] = [
    "mass", "g", "bore", "rod", "H", "speed", "t_move", "t_ramp", "dead_length", "stroke", "bulk_modulus", "density",
    "viscosity_cst", "k_delta", "k_l", "p_back", "air_fraction", "polytropic_index", "p_atm", "wall_compliance",
    "leak_internal", "leak_external_lower", "leak_external_upper", "vent_conductance", "friction_viscous",
    // Not in the linear columns (MODEL.md): derivative 0, exactly.
    "friction_coulomb", "friction_pressure", "stop_stiffness", "stop_damping",
];

fn s(k: &'static str, v: &str) -> (&'static str, String) {
    (k, v.to_string())
}

/// The extension cases: each term alone, then all together (lowering, n = 1.2, a ramp).
fn extension_cases() -> Vec<(&'static str, f64, Direction, Vec<(&'static str, String)>)> {
    let friction = vec![s("friction_coulomb", "5000"), s("friction_pressure", "1e-4"), s("friction_breakaway_ratio", "1.3"), s("friction_viscous", "2e4")];
    let stops = vec![s("stop_stiffness", "5e9"), s("stop_damping", "1e6")];
    let mut all = vec![
        s("air_fraction", "0.008"),
        s("polytropic_index", "1.2"),
        s("wall_compliance", "3e-10"),
        s("leak_internal", "3e-13"),
        s("leak_external_lower", "1e-13"),
        s("leak_external_upper", "2e-13"),
        s("hold", "rod_vented"),
        s("vent_conductance", "2e-12"),
        s("t_ramp", "0.5"),
    ];
    all.extend(friction.clone());
    all.extend(stops.clone());
    vec![
        ("air", 5.0, Direction::Hoist, vec![s("air_fraction", "0.01")]),
        ("wall", 5.0, Direction::Hoist, vec![s("wall_compliance", "5e-10")]),
        ("leakage", 5.0, Direction::Hoist, vec![s("leak_internal", "1e-12"), s("leak_external_lower", "2e-13"), s("leak_external_upper", "1e-13")]),
        ("vent", 5.0, Direction::Lower, vec![s("hold", "rod_vented"), s("vent_conductance", "1e-11")]),
        ("friction", 2.0, Direction::Hoist, friction),
        ("stops", 8.0, Direction::Lower, stops),
        ("all", 8.0, Direction::Lower, all),
    ]
}

/// With every extension term on, one at a time and all together, the exact elasticity of every
/// linear column to every input equals the central difference of the output column.
///
/// The differences are extrapolated (h = 2e-4 and 1e-4, Richardson), so what is left is the
/// h⁴ term and the rounding of faer's eigenvalues over 2h, largest for zeta_lin (the real part
/// of the pair is ~1e-5 of its modulus). Measured max |differences − exact| by output
/// (k_hyd, f_n_lin, f_d_lin, zeta_lin): 4.6e-12, 6.2e-12, 6.3e-12, 1.2e-10 (the plain central
/// difference at h = 1e-4 is off by up to 3e-7, k_hyd to H near a stroke end); bounds 3x.
#[test]
fn exact_elasticities_with_extension_terms_equal_central_differences() {
    const BOUND: [f64; 4] = [1.5e-11, 2e-11, 2e-11, 3.5e-10];
    let mut worst = 0.0f64;
    let mut worst_by = [0.0f64; 4];
    let mut tested = std::collections::BTreeSet::new();
    for (name, h0, dir, set) in extension_cases() {
        let cyl = case(h0, dir, &set);
        assert!(cyl.terms().any(), "{name}");
        for key in FACTORS {
            let theta = num(&cyl, key);
            let ex: Vec<f64> = EXACT_OUTPUTS.iter().map(|o| exact_elasticity(&cyl, o, key).unwrap()).collect();
            if theta == 0.0 {
                // An input at 0 has elasticity θ·dy/dθ/y = 0.
                assert!(ex.iter().all(|e| *e == 0.0), "{name}/{key}: {ex:?}");
                continue;
            }
            let Some(fd) = central(h0, dir, &set, key, 2e-4) else { continue };
            tested.insert(key);
            for (i, o) in EXACT_OUTPUTS.iter().enumerate() {
                let err = (fd[i] - ex[i]).abs();
                eprintln!("{name:>8} {o:>8} / {key:<20} exact {:+.10}  differences {:+.10}  |diff| {err:.1e}", ex[i], fd[i]);
                if key.starts_with("friction_") && key != "friction_viscous" || key.starts_with("stop_") {
                    assert_eq!(ex[i], 0.0, "{name}: {o} does not depend on {key}");
                    assert_eq!(fd[i], 0.0, "{name}: {o} does not depend on {key}");
                }
                worst = worst.max(err);
                worst_by[i] = worst_by[i].max(err);
                assert!(err <= BOUND[i], "{name}: {o} w.r.t. {key}: exact {} vs differences {}", ex[i], fd[i]);
            }
        }
    }
    eprintln!("max |exact - differences| = {worst:.2e}, by output {:?}", worst_by.map(|w| format!("{w:.1e}")));
    assert_eq!(tested.len(), FACTORS.len(), "every factor compared in some case: {tested:?}");
}

/// The figures of the bug report (issue 19), now right: with air_fraction = 0.01 the elasticity
/// of k_hyd to bulk_modulus is 0.866 (was 1.000), to H −0.507 (was −0.220), to air_fraction
/// −0.134 (was 0); with leakage, zeta_lin's elasticity to k_delta is no longer 1 (the leakage
/// damps the hold whatever the gap): 0.356 at C_i = 1e-12, as the central difference says.
#[test]
fn the_reported_cases() {
    let air = case(5.0, Direction::Hoist, &[s("air_fraction", "0.01")]);
    let e = |c: &Cylinder, o: &str, k: &str| exact_elasticity(c, o, k).unwrap();
    assert!((e(&air, "k_hyd", "bulk_modulus") - 0.866).abs() < 5e-4, "{}", e(&air, "k_hyd", "bulk_modulus"));
    assert!((e(&air, "k_hyd", "H") + 0.507).abs() < 5e-4, "{}", e(&air, "k_hyd", "H"));
    assert!((e(&air, "k_hyd", "air_fraction") + 0.134).abs() < 5e-4, "{}", e(&air, "k_hyd", "air_fraction"));
    let leak = case(5.0, Direction::Hoist, &[s("leak_internal", "1e-12")]);
    let fd = central(5.0, Direction::Hoist, &[s("leak_internal", "1e-12")], "k_delta", 2e-4).unwrap()[3];
    assert!((e(&leak, "zeta_lin", "k_delta") - fd).abs() < 1e-7 && (fd - 0.3556).abs() < 1e-4, "{} vs {fd}", e(&leak, "zeta_lin", "k_delta"));
}

/// The paper model's closed form (MODEL.md, the previous `analyze::exact`), on duals.
fn paper_closed_form(cyl: &Cylinder, key: &str) -> [Dual; 4] {
    let get = |k: &str| if k == key { Dual::variable(num(cyl, k)) } else { Dual::constant(num(cyl, k)) };
    let c = |x: f64| Dual::constant(x);
    let (bore, rod) = (get("bore"), get("rod"));
    let al = c(PI / 4.0) * bore * bore;
    let au = c(PI / 4.0) * (bore * bore - rod * rod);
    let x = get("H") + c(cyl.derived.sign) * get("speed") * (get("t_move") - get("t_ramp"));
    let vl = al * (x + get("dead_length"));
    let vu = au * (get("stroke") - x + get("dead_length"));
    let k = get("bulk_modulus") * (al * al / vl + au * au / vu);
    let damping = c(PI) * get("density") * get("viscosity_cst") * c(1e-6) * get("k_delta") * get("k_l") * bore;
    let m = get("mass");
    let omega = (k / m).sqrt();
    let zeta = damping / (c(2.0) * (k * m).sqrt());
    let f_n = omega / c(2.0 * PI);
    [k, f_n, f_n * (c(1.0) - zeta * zeta).sqrt(), zeta]
}

/// For the paper model the exact elasticities are what the closed form gave (to rounding:
/// measured max difference 1.4e-14, through the eigenvalues instead of the closed form), for every
/// factor, at the paper's positions and directions.
#[test]
fn paper_model_elasticities_are_the_closed_form() {
    let mut worst = 0.0f64;
    for (h, dir) in [(0.0, Direction::Hoist), (5.0, Direction::Hoist), (8.0, Direction::Hoist), (10.0, Direction::Lower), (5.0, Direction::Lower), (2.0, Direction::Lower)] {
        for oil in ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"] {
            let cyl = case(h, dir, &[s("oil", oil)]);
            for key in FACTORS {
                let theta = num(&cyl, key);
                let cf = paper_closed_form(&cyl, key);
                for (i, o) in EXACT_OUTPUTS.iter().enumerate() {
                    let want = if theta == 0.0 { 0.0 } else { theta * cf[i].d / cf[i].v };
                    let got = exact_elasticity(&cyl, o, key).unwrap();
                    let err = (got - want).abs();
                    worst = worst.max(err);
                    assert!(err <= 3e-14 * (1.0 + want.abs()), "H = {h} {dir:?} {oil}: {o} / {key}: {got} vs closed form {want}");
                }
            }
            // The identities of the closed form: k ∝ E, ω_n ∝ m^(-1/2), ζ ∝ k_δ.
            assert!((exact_elasticity(&cyl, "k_hyd", "bulk_modulus").unwrap() - 1.0).abs() < 1e-14);
            assert!((exact_elasticity(&cyl, "f_n_lin", "mass").unwrap() + 0.5).abs() < 1e-13);
            assert!((exact_elasticity(&cyl, "zeta_lin", "k_delta").unwrap() - 1.0).abs() < 1e-13);
        }
    }
    eprintln!("max |exact - closed form| = {worst:.2e}");
}

/// `Real for Dual` is what the model's physics are written for: the right-hand side on duals
/// gives the value bit for bit and its partial derivatives along each state equal to central
/// differences, every extension term on (friction's Stribeck peak, air, wall, leakage, vent).
/// Measured max relative difference 7.1e-10 (h² truncation: dv/dt through tanh(v/v_Coul)); bound 2e-9.
#[test]
fn the_right_hand_side_on_duals() {
    let cyl = case(3.0, Direction::Lower, &extension_cases().pop().unwrap().3);
    let y = [3.01, -0.002, cyl.initial_state()[2] * 1.02, 1.1e6];
    let cd = cyl.coeffs.splat::<Dual>();
    let mut worst = 0.0f64;
    for (j, h) in [(0usize, 1e-5), (1, 1e-7), (2, 10.0), (3, 10.0)] {
        let yd: [Dual; 4] = std::array::from_fn(|i| if i == j { Dual::variable(y[i]) } else { Dual::constant(y[i]) });
        for held in [false, true] {
            let f = hydrosweep::model::physics::rhs(&cd, 0.7, held, yd);
            let f0 = hydrosweep::model::physics::rhs(&cyl.coeffs, 0.7, held, y);
            let (mut yp, mut ym) = (y, y);
            yp[j] += h;
            ym[j] -= h;
            let (fp, fm) = (hydrosweep::model::physics::rhs(&cyl.coeffs, 0.7, held, yp), hydrosweep::model::physics::rhs(&cyl.coeffs, 0.7, held, ym));
            for i in 0..4 {
                assert_eq!(f[i].v.to_bits(), f0[i].to_bits());
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                // The scale of the column: |f_i|/|y_j| (a derivative that is 0 must be 0 to rounding of f_i over 2h).
                let scale = fd.abs().max(1e-6 * (f0[i].abs() + 1e-30) / h);
                let rel = (f[i].d - fd).abs() / scale;
                eprintln!("df{i}/dy{j} held {held}: dual {:+.10e} differences {fd:+.10e} rel {rel:.1e}", f[i].d);
                worst = worst.max(rel);
                assert!(rel <= 2e-9, "df{i}/dy{j} held {held}: dual {} vs differences {fd}", f[i].d);
            }
        }
    }
    eprintln!("max relative difference {worst:.1e}");
}
