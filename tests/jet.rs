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
    v.push(("friction (in its band)", base(&fr, 0.0, 0.004), fr));
    let st = c(0.01, Direction::Lower, &[("stop_stiffness", "5e9"), ("stop_damping", "1e6"), ("t_move", "0.01")]);
    v.push(("stops (in contact)", base(&st, -0.0101, -0.01), st));
    v.into_iter().map(|(n, y, c)| (n, c, y)).collect()
}

/// With each extension term on: order 1 is the right-hand side (to rounding), order 2 is half
/// its derivative along the solution (central differences), and the whole series over the step
/// the integrator takes from there (a tenth of a period, the first switch or the error bound)
/// sums to an independent reference: classical RK4 with 4000 steps (converged: 2000 steps agree
/// within 1e-3 of the tolerance). Measured: 2 c2 within 3.9e-9 of the differences (bound
/// 1.2e-8); the series within 0.34 of the step's tolerance atol + rtol |y| of RK4 (bound 1,
/// what the error bound promises; the largest in friction's band, where the error bound sets
/// the step).
#[test]
fn jet_with_extension_terms_matches_derivatives_and_a_reference_integration() {
    let opts = hydrosweep::simulate::SolverSettings::default().options();
    let (mut worst_c2, mut worst_rk) = (0.0f64, 0.0f64);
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
                let d = (2.0 * s[2][i] - d2).abs() / d2.abs().max(1e-300);
                worst_c2 = worst_c2.max(d);
                assert!(d <= 1.2e-8, "{name}: 2 c2[{i}] = {} vs differences {d2}", 2.0 * s[2][i]);
            }
            // The step the integrator takes from here at the default tolerances: the cap (a
            // tenth of a period here), the first switch, the error bound.
            let w = (cyl.coeffs.bulk * cyl.coeffs.inv_mass * cyl.coeffs.area_lower / (y[0] + cyl.coeffs.dead)).sqrt();
            let cap = 0.1 * 2.0 * std::f64::consts::PI / w;
            let cap = jet::first_switch(&cyl.coeffs, &s, cap).unwrap_or(cap).min(cap);
            let tau = hydrosweep::ode::taylor::error_step(&s, &y, &opts, cap);
            let ys = horner_all(&s, tau);
            let (r1, r2) = (rk4(&cyl, &piece, t, y, tau, 2000), rk4(&cyl, &piece, t, y, tau, 4000));
            for i in 0..4 {
                // In units of the step's tolerance atol_i + rtol |y_i|, which the error bound
                // targets for the truncation.
                let tol = opts.atol[i] + opts.rtol * y[i].abs();
                let (d, self_err) = ((ys[i] - r2[i]).abs() / tol, (r1[i] - r2[i]).abs() / tol);
                worst_rk = worst_rk.max(d);
                assert!(self_err < 1e-3, "{name}: the reference is not converged ({self_err:e} tol)");
                assert!(d <= 1.0, "{name}: y[{i}]({tau:.2e}): series {} vs RK4 {} ({d:.1e} tol)", ys[i], r2[i]);
            }
        }
    }
    eprintln!("max relative difference: 2 c2 against differences {worst_c2:.1e}, series against RK4 {worst_rk:.1e} tol");
}

/// The columns compared between methods, with the output's scale for a relative difference.
fn metrics(o: &hydrosweep::RunOutput) -> [(&'static str, f64, f64); 8] {
    let p = o.p_lower_max.abs();
    [
        ("x_stop", o.x_stop, 1.0),
        ("f_sim", o.f_sim, o.f_sim.abs()),
        ("zeta_sim", o.zeta_sim, o.zeta_sim.abs()),
        ("x_amplitude", o.x_amplitude, o.x_amplitude.abs()),
        ("x_center", o.x_center, o.x_amplitude.abs()),
        ("v_max", o.v_max, o.v_max.abs()),
        ("p_lower_max", o.p_lower_max, p),
        ("p_upper_min", o.p_upper_min, p),
    ]
}

/// Full transients with every extension term under the Taylor series (the jet's expansion and
/// its switches) against DOP853 at rtol 1e-12 (`SolverSettings::reference`): each metric's
/// relative difference at the default tolerances and at rtol 1e-11, the end-stop case with
/// contact included (lowering onto the lower stop: swing 1.27 mm about x_nom = 0.5 mm).
/// Bounds: 3x the measured max relative difference over the metrics, per case and tolerance
/// (the largest is zeta_sim's everywhere but the realistic case). With end stops the
/// reference is the weak side: DOP853's own zeta_sim moves by 7e-4 between rtol 1e-10 and
/// 1e-12 (CLI), while the series converges to 6e-9 ([`end_stop_contact_converges_under_the_taylor_series`]).
/// Since DOP853's step is capped by the contact's time scale (issue 29) its zeta_sim at rtol
/// 1e-10 sits 7.5e-5 from the series' (default and tight alike, which agree with each other),
/// against 1.4e-5 before: the bound of the stops case is 3x that, 0.023 of the zeta_sim bound.
#[test]
fn taylor_series_with_extension_terms_agrees_with_dop853() {
    use hydrosweep::simulate::{simulate_taylor_all_terms, simulate_with, MethodKind, SolverSettings, Workspace};
    let cases: Vec<(&str, Cylinder, f64, f64)> = vec![
        ("air", case(5.0, Direction::Hoist, &[("air_fraction", "0.005")]), 3.3e-5, 6e-9),
        ("wall", case(5.0, Direction::Lower, &[("wall_compliance", "5e-10")]), 7e-10, 5e-9),
        ("leakage", case(2.0, Direction::Hoist, &[("leak_internal", "1e-12"), ("leak_external_lower", "2e-13"), ("leak_external_upper", "1e-13")]), 3e-7, 3.3e-10),
        ("vent", case(5.0, Direction::Lower, &[("hold", "rod_vented"), ("vent_conductance", "1e-11")]), 3e-9, 1.7e-10),
        ("friction", case(5.0, Direction::Hoist, &[("friction_coulomb", "5000"), ("friction_pressure", "1e-4"), ("friction_breakaway_ratio", "1.3"), ("friction_v_breakaway", "0.003")]), 1.3e-7, 1e-9),
        ("stops", case(1.0005, Direction::Lower, &[("speed", "0.2"), ("stop_stiffness", "5e9"), ("stop_damping", "1e6")]), 2.3e-4, 2.3e-4),
        ("realistic", case(8.0, Direction::Lower, &[("air_fraction", "0.005"), ("friction_coulomb", "5000"), ("friction_breakaway_ratio", "1.3"), ("friction_v_breakaway", "0.003"), ("leak_internal", "3e-13"), ("stop_stiffness", "5e9"), ("stop_damping", "1e6")]), 6e-7, 2.6e-9),
    ];
    let reference = SolverSettings::reference(MethodKind::Dop853);
    let default = SolverSettings::default();
    let tight = SolverSettings { rtol: 1e-11, atol_x: 1e-13, atol_v: 1e-13, atol_p: 1e-5, ..default };
    let mut ws = Workspace::default();
    // DOP853 fails at rtol 1e-12 on an end-stop contact ("step size underflow", issue 19): there
    // the reference is DOP853 at rtol 1e-10, which converges (1e-10 and 1e-12 agree to 1e-6 on
    // every metric but zeta_sim, 7e-4, from the CLI).
    let reference_stops = SolverSettings { rtol: 1e-10, atol_x: 1e-12, atol_v: 1e-12, atol_p: 1e-4, ..reference };
    for (name, cyl, bound_default, bound_tight) in &cases {
        let r = simulate_with(cyl, if cyl.terms().stops { &reference_stops } else { &reference }, &mut ws, None);
        assert!(r.status == hydrosweep::Status::Ok, "{name}: reference {}", r.message);
        for (label, s, bound) in [("default", &default, *bound_default), ("tight", &tight, *bound_tight)] {
            let t = simulate_taylor_all_terms(cyl, s, &mut ws, None);
            assert!(t.status == hydrosweep::Status::Ok, "{name} {label}: {}", t.message);
            let (mut worst, mut which) = (0.0f64, "");
            for ((m, a, scale), (_, b, _)) in metrics(&t).into_iter().zip(metrics(&r)) {
                if a.is_nan() && b.is_nan() {
                    continue; // both methods: no swing to measure (e.g. friction holds the piston)
                }
                let d = (a - b).abs() / scale;
                if d > worst {
                    (worst, which) = (d, m);
                }
                assert!(d <= bound, "{name} {label}: {m} taylor {a} vs dop853 {b} (relative {d:.1e})");
            }
            eprintln!("{name:>10} {label:>7}: max relative difference {worst:.1e} ({which}; {} steps, {} rejected; reference {} steps)", t.stats.n_steps, t.stats.n_rejected, r.stats.n_steps);
        }
    }
}

/// The end-stop contact (issue 19: DOP853 does not converge as rtol tightens and fails at
/// 1e-12): under the Taylor series, whose steps end at the contact and release switches, the
/// solution converges: the 607 x extrema of rtol 1e-10 and 1e-11 are those of 1e-12, within
/// (measured) 4.7e-10 s and 2.7e-12 m, and every metric within 6.1e-9 relative (zeta_sim;
/// the others within 1.4e-9); bounds 3x. The lower extrema late in the record graze the stop (1 µm into it): before the
/// grazing test of `jet::first_switch` those contacts were missed at some tolerances and the
/// extrema drifted by 1.5e-5 s.
#[test]
fn end_stop_contact_converges_under_the_taylor_series() {
    use hydrosweep::simulate::{simulate_taylor_all_terms, SolverSettings, Workspace};
    let cyl = case(1.0005, Direction::Lower, &[("speed", "0.2"), ("stop_stiffness", "5e9"), ("stop_damping", "1e6")]);
    let at = |rtol: f64| {
        let s = SolverSettings { rtol, atol_x: rtol * 0.1, atol_v: rtol * 0.01, atol_p: rtol * 1e6, ..SolverSettings::default() };
        let mut ws = Workspace::default();
        let o = simulate_taylor_all_terms(&cyl, &s, &mut ws, None);
        assert_eq!(o.status, hydrosweep::Status::Ok, "{}", o.message);
        let ext: Vec<(f64, f64, bool)> = ws.extrema.iter().map(|e| (e.t, e.x, e.is_max)).collect();
        (o, ext)
    };
    let (c, ec) = at(1e-12);
    assert!(c.x_amplitude > c.x_center && ec.iter().any(|e| e.1 < 0.0), "the swing reaches the lower stop at x = 0");
    let (mut dt, mut dx, mut dm) = (0.0f64, 0.0f64, 0.0f64);
    for rtol in [1e-10, 1e-11] {
        let (a, ea) = at(rtol);
        assert_eq!(ea.len(), ec.len(), "rtol {rtol}: extrema");
        for (k, (p, q)) in ea.iter().zip(&ec).enumerate() {
            assert_eq!(p.2, q.2);
            if (p.0 - q.0).abs() > dt || (p.1 - q.1).abs() > dx {
                eprintln!("rtol {rtol:.0e} extremum {k}: {p:?} vs {q:?}");
            }
            dt = dt.max((p.0 - q.0).abs());
            dx = dx.max((p.1 - q.1).abs());
        }
        for ((m, x, scale), (_, z, _)) in metrics(&a).into_iter().zip(metrics(&c)) {
            let d = (x - z).abs() / scale;
            eprintln!("rtol {rtol:.0e} {m:>12}: {x:.12e} vs {z:.12e} ({d:.1e})");
            dm = dm.max(d);
        }
    }
    eprintln!("{} extrema; max |dt| {dt:.1e} s, |dx| {dx:.1e} m, continuous metrics {dm:.1e}", ec.len());
    assert!(dt <= 1.5e-9 && dx <= 8e-12 && dm <= 2e-8, "{dt:e} {dx:e} {dm:e}");
}
