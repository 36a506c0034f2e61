//! The 3-state eigen analysis against the closed form of MODEL.md, and by residual.

use faer::{c64, Mat};
use hydrosweep::model::linear::{analyse, closed_form, hold_matrix};
use hydrosweep::model::{Direction, OilCatalog, Params, BUILTIN_OILS};

fn spread() -> Vec<hydrosweep::model::Cylinder> {
    let oils = OilCatalog::default();
    let mut out = vec![];
    for (i, h) in [0.0, 0.7, 3.3, 5.0, 8.9, 10.0].into_iter().enumerate() {
        for (j, (oil, ..)) in BUILTIN_OILS.iter().enumerate() {
            for (bore, rod) in [(0.25, 0.12), (0.3, 0.2), (0.4, 0.28)] {
                for k_delta in [2e3, 4e4] {
                    let dir = if h > 5.0 || (i + j) % 2 == 0 { Direction::Lower } else { Direction::Hoist };
                    let mut p = Params::new(h, dir);
                    p.oil = oil.to_string();
                    p.bore = bore;
                    p.rod = rod;
                    p.k_delta = k_delta;
                    p.mass = 2.0e4 + 1.0e4 * i as f64;
                    if let Ok(c) = p.resolve(&oils) {
                        out.push(c);
                    }
                }
            }
        }
    }
    // A heavily damped design (thick oil, long piston), still underdamped, and an overdamped one.
    for visc in [5.0e3, 5.0e6] {
        let mut p = Params::new(5.0, Direction::Hoist);
        p.viscosity_cst = Some(visc);
        p.k_delta = 4e4;
        p.k_l = 1.5;
        out.push(p.resolve(&oils).unwrap());
    }
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn eigenvalues_match_the_closed_form() {
    let cases = spread();
    assert!(cases.len() > 60, "{} cases", cases.len());
    for c in &cases {
        let l = analyse(c).unwrap();
        let (omega_n, zeta, lp) = closed_form(c);
        let scale = omega_n;
        if zeta < 1.0 {
            assert!(rel(l.eig[0].re, lp.re) < 1e-9 || (l.eig[0].re - lp.re).abs() < 1e-12 * scale, "{:?} vs {lp:?}", l.eig[0]);
            assert!(rel(l.eig[0].im, lp.im) < 1e-9, "{:?} vs {lp:?}", l.eig[0]);
            assert!(rel(l.eig[1].im, -lp.im) < 1e-9);
            assert!(rel(l.eig[1].re, lp.re) < 1e-9 || (l.eig[1].re - lp.re).abs() < 1e-12 * scale);
            assert!(rel(l.f_d_lin, lp.im / (2.0 * std::f64::consts::PI)) < 1e-9);
        } else {
            // Overdamped: a real pair −ζω ± ω√(ζ²−1); eig1 is the larger.
            let s = omega_n * (zeta * zeta - 1.0).sqrt();
            assert!(rel(l.eig[0].re, -zeta * omega_n + s) < 1e-9, "{:?}", l.eig);
            assert!(rel(l.eig[1].re, -zeta * omega_n - s) < 1e-9);
            assert_eq!(l.f_d_lin, 0.0);
        }
        assert!(rel(l.f_n_lin, omega_n / (2.0 * std::f64::consts::PI)) < 1e-9);
        assert!(rel(l.zeta_lin, zeta) < 1e-9, "zeta {} vs {}", l.zeta_lin, zeta);
        assert!(l.eig[2].norm() < 1e-9 * omega_n, "pre-load mode {:?}", l.eig[2]);
        // Eq. (7) per chamber, springs in parallel, volumes at x_nom (written out here).
        let (p, d) = (&c.inputs, &c.derived);
        let vl = d.area_lower * (d.x_nominal + p.dead_length);
        let vu = d.area_upper * (p.stroke - d.x_nominal + p.dead_length);
        let k = p.bulk_modulus * (d.area_lower.powi(2) / vl + d.area_upper.powi(2) / vu);
        assert!(rel(l.k_hyd, k) < 1e-14, "{} vs {k}", l.k_hyd);
    }
}

#[test]
fn eigenpairs_have_small_residuals() {
    for c in spread() {
        let a = hold_matrix(&c);
        let m = Mat::<f64>::from_fn(3, 3, |i, j| a[i][j]);
        let evd = m.eigen().unwrap();
        let (u, s) = (evd.U(), evd.S());
        let norm_a: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        for k in 0..3 {
            let lambda: c64 = s.column_vector()[k];
            let mut res = 0.0;
            let mut vnorm = 0.0;
            for i in 0..3 {
                let mut av = c64::new(0.0, 0.0);
                for j in 0..3 {
                    av += c64::new(a[i][j], 0.0) * u[(j, k)];
                }
                res += (av - lambda * u[(i, k)]).norm_sqr();
                vnorm += u[(i, k)].norm_sqr();
            }
            assert!(res.sqrt() <= 1e-12 * norm_a * vnorm.sqrt(), "residual {} for λ = {lambda:?}", res.sqrt());
        }
    }
}

#[test]
fn paper_default_frequency() {
    // MODEL.md / issue #2: hoist from H = 5 m, ISO VG32, f_d_lin ≈ 3.72 Hz.
    let c = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let l = analyse(&c).unwrap();
    assert!((l.f_d_lin - 3.72).abs() < 0.005, "{}", l.f_d_lin);
    // ζ from Eq. (13) alone is tiny, about 1e-4.
    assert!(l.zeta_lin > 5e-5 && l.zeta_lin < 5e-4, "{}", l.zeta_lin);
}
