//! Sobol' indices from the sparse polynomial chaos expansion (`sensitivity::pce`): Ishigami
//! against its analytic indices, and the fit's own guarantees.

use hydrosweep::sensitivity::pce::{fit_pce, germ_coordinate, Germ, PceOptions};
use hydrosweep::sensitivity::SobolSequence;
use std::f64::consts::PI;

/// Analytic Ishigami indices (a = 7, b = 0.1): (S1, ST).
fn ishigami_truth() -> ([f64; 3], [f64; 3]) {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

fn ishigami(x: &[f64]) -> f64 {
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

/// n scrambled Sobol' points: germ coordinates (row-major) and outputs.
fn sample(n: u64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let seq = SobolSequence::new(3, seed).unwrap();
    let mut u = [0.0; 3];
    let (mut xi, mut y) = (Vec::new(), Vec::new());
    for i in 0..n {
        seq.point(i, &mut u);
        let x: Vec<f64> = u.iter().map(|&v| -PI + 2.0 * PI * v).collect();
        y.push(ishigami(&x));
        xi.extend(u.iter().map(|&v| germ_coordinate(Germ::Legendre, v)));
    }
    (xi, y)
}

#[test]
fn ishigami_n256_within_0_002_of_the_analytic_indices() {
    let (s1, st) = ishigami_truth();
    let mut worst: f64 = 0.0;
    for seed in [1, 2, 3, 7, 11] {
        let (xi, y) = sample(256, seed);
        let fit = fit_pce("y", &xi, &[Germ::Legendre; 3], &y, &PceOptions::default()).unwrap();
        let s = fit.indices();
        for i in 0..3 {
            let e = (s.s1[i] - s1[i]).abs().max((s.st[i] - st[i]).abs());
            worst = worst.max(e);
            assert!(e < 0.002, "seed {seed} factor {i}: S1 {} ST {} (degree {}, {} terms, LOO {:.2e})", s.s1[i], s.st[i], fit.degree, fit.terms.len(), fit.loo_error);
        }
        assert!(fit.loo_error < 1e-3, "{}", fit.loo_error);
        eprintln!("seed {seed}: degree {} terms {} LOO {:.2e}", fit.degree, fit.terms.len(), fit.loo_error);
    }
    eprintln!("worst |error| over 5 seeds: {worst:.2e}");
}
