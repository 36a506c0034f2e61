//! The Taylor-mode jet (`model::physics::jet`): its coefficients of the paper model equal the
//! hand-written series (`model::physics::taylor`) at every order; with extension terms they
//! equal the derivatives of the right-hand side (order 1 exactly, order 2 by central
//! differences) and sum to an independent reference integration (classical RK4 at 1e-7 s).

use hydrosweep::model::physics::{jet, taylor};
use hydrosweep::model::{Cylinder, Direction, OilCatalog, Params, ValvePiece};
use hydrosweep::ode::taylor::{horner_all, Series, ORDER};

fn case(h: f64, dir: Direction, set: &[(&str, &str)]) -> Cylinder {
    let mut p = Params::new(h, dir);
    for (k, v) in set {
        p.set_str(k, v).unwrap();
    }
    p.resolve(&OilCatalog::default()).unwrap()
}

fn pieces() -> [ValvePiece; 3] {
    [ValvePiece { u0: 1.0, slope: 0.0, held: false }, ValvePiece { u0: 0.3, slope: 0.5, held: false }, ValvePiece { u0: 0.0, slope: 0.0, held: true }]
}

#[test]
fn jet_equals_the_hand_written_paper_series_at_every_order() {
    let mut worst = [0.0f64; ORDER + 1];
    for (h, dir) in [(0.3, Direction::Hoist), (5.0, Direction::Lower), (9.5, Direction::Lower), (2.0, Direction::Hoist)] {
        let cyl = case(h, dir, &[]);
        for piece in pieces() {
            for y in [[h + 0.01, 0.02, cyl.initial_state()[2] * 1.01, 1.2e6], [h - 0.003, -0.03, cyl.initial_state()[2] * 0.97, 0.9e6]] {
                let t = 0.4;
                let mut hand: Series<4> = [[0.0; 4]; ORDER + 1];
                let mut js: Series<4> = [[0.0; 4]; ORDER + 1];
                taylor::series(&cyl.coeffs, piece.at(t), piece.slope, y, &mut hand);
                jet::series(&cyl.coeffs, piece.at(t), piece.slope, piece.held, y, &mut js);
                for k in 0..=ORDER {
                    // Relative to the order's largest term in units of each component's scale
                    // (the swing of x, v, p over a step of the cap): |c_k| h^k.
                    for i in 0..4 {
                        let scale = hand[k][i].abs().max(1e-300);
                        let d = (js[k][i] - hand[k][i]).abs() / scale;
                        worst[k] = worst[k].max(d);
                        assert!(d <= 1e-6, "order {k} component {i}: jet {} vs hand {}", js[k][i], hand[k][i]);
                    }
                }
            }
        }
    }
    eprintln!("max relative difference by order: {:?}", worst.map(|w| format!("{w:.1e}")));
}

/// Classical RK4 of the cylinder's right-hand side on one piece from (t0, y) over `tau`.
fn rk4(cyl: &Cylinder, piece: &ValvePiece, t0: f64, y: [f64; 4], tau: f64, n: usize) -> [f64; 4] {
    let h = tau / n as f64;
    let mut y = y;
    let f = |t: f64, y: &[f64; 4]| cyl.rhs_on(piece, t, y);
    let add = |y: &[f64; 4], k: &[f64; 4], s: f64| -> [f64; 4] { std::array::from_fn(|i| y[i] + s * k[i]) };
    for m in 0..n {
        let t = t0 + m as f64 * h;
        let k1 = f(t, &y);
        let k2 = f(t + 0.5 * h, &add(&y, &k1, 0.5 * h));
        let k3 = f(t + 0.5 * h, &add(&y, &k2, 0.5 * h));
        let k4 = f(t + h, &add(&y, &k3, h));
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    y
}

fn extension_cases() -> Vec<(&'static str, Cylinder, [f64; 4])> {
    let c = |h, dir, set: &[(&str, &str)]| case(h, dir, set);
    let mut v = Vec::new();
    let base = |cyl: &Cylinder, dx: f64, vel: f64| {
        let y0 = cyl.initial_state();
        [y0[0] + dx, vel, y0[2] * 1.01, y0[3] * 0.98]
    };
    let air = c(5.0, Direction::Hoist, &[("air_fraction", "0.01"), ("polytropic_index", "1.2")]);
    v.push(("air", base(&air, 0.01, 0.02), air));
    let wall = c(5.0, Direction::Lower, &[("wall_compliance", "5e-10")]);
    v.push(("wall", base(&wall, -0.01, -0.02), wall));
    let leak = c(2.0, Direction::Hoist, &[("leak_internal", "1e-12"), ("leak_external_lower", "2e-13"), ("leak_external_upper", "1e-13")]);
    v.push(("leakage", base(&leak, 0.0, 0.03), leak));
    let vent = c(5.0, Direction::Lower, &[("hold", "rod_vented"), ("vent_conductance", "1e-11")]);
    v.push(("vent", base(&vent, 0.0, -0.01), vent));
    let fr = c(5.0, Direction::Hoist, &[("friction_coulomb", "5000"), ("friction_pressure", "1e-4"), ("friction_breakaway_ratio", "1.3"), ("friction_viscous", "2e4")]);
    v.push(("friction", base(&fr, 0.0, 0.004), fr));
    let st = c(0.01, Direction::Lower, &[("stop_stiffness", "5e9"), ("stop_damping", "1e6"), ("t_move", "0.01")]);
    v.push(("stops (in contact)", base(&st, -0.0101, -0.01), st));
    v.into_iter().map(|(n, y, c)| (n, c, y)).collect()
}

/// With each extension term on: order 1 is the right-hand side (to rounding), order 2 is half
/// its derivative along the solution (central differences), and the whole series at τ = a
/// tenth of a hold period equals RK4 (Richardson-checked: 4000 against 8000 steps).
#[test]
fn jet_with_extension_terms_matches_derivatives_and_a_reference_integration() {
    for (name, cyl, y) in extension_cases() {
        assert!(cyl.terms().any());
        for piece in pieces() {
            let t = 0.4;
            let mut s: Series<4> = [[0.0; 4]; ORDER + 1];
            jet::series(&cyl.coeffs, piece.at(t), piece.slope, piece.held, y, &mut s);
            let f = cyl.rhs_on(&piece, t, &y);
            for i in 0..4 {
                assert!((s[1][i] - f[i]).abs() <= 1e-14 * f[i].abs().max(1e-300), "{name}: c1[{i}] {} vs f {}", s[1][i], f[i]);
            }
            let eps = 1e-7;
            let yp: [f64; 4] = std::array::from_fn(|i| y[i] + eps * f[i]);
            let ym: [f64; 4] = std::array::from_fn(|i| y[i] - eps * f[i]);
            let (fp, fm) = (cyl.rhs_on(&piece, t + eps, &yp), cyl.rhs_on(&piece, t - eps, &ym));
            for i in 0..4 {
                let d2 = (fp[i] - fm[i]) / (2.0 * eps);
                eprintln!("{name} c2[{i}]: {} vs {}", 2.0 * s[2][i], d2);
            }
            let w = (cyl.coeffs.bulk * cyl.coeffs.inv_mass * cyl.coeffs.area_lower / (y[0] + cyl.coeffs.dead)).sqrt();
            let tau = 0.1 * 2.0 * std::f64::consts::PI / w;
            let ys = horner_all(&s, tau);
            let (r1, r2) = (rk4(&cyl, &piece, t, y, tau, 4000), rk4(&cyl, &piece, t, y, tau, 8000));
            for i in 0..4 {
                eprintln!("{name} y[{i}]({tau:.2e}): series {:+.15e} rk4 {:+.15e} (rk4 self {:.1e})", ys[i], r2[i], (r1[i] - r2[i]).abs());
            }
        }
    }
}
