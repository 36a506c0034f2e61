//! Fit time and accuracy of the sparse PCE on Ishigami (scrambled Sobol' points):
//! `cargo run --release --example pce_ishigami -- N SEED [R]` (R > 1: run j is point ⌊j/R⌋ of
//! replicate j mod R, each replicate its own scramble, as `[sensitivity] replicates`).
use hydrosweep::sensitivity::pce::{fit_pce, germ_coordinate, Germ, PceOptions};
use hydrosweep::sensitivity::{replicate_seed, SobolSequence};
use std::f64::consts::PI;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1024);
    let seed: u64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let r: u64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1);
    let seqs: Vec<SobolSequence> = (0..r).map(|k| SobolSequence::new(3, replicate_seed(seed, k)).unwrap()).collect();
    let mut u = [0.0; 3];
    let (mut xi, mut y) = (Vec::new(), Vec::new());
    for i in 0..n {
        seqs[(i % r) as usize].point(i / r, &mut u);
        let x: Vec<f64> = u.iter().map(|&v| -PI + 2.0 * PI * v).collect();
        y.push(x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin());
        xi.extend(u.iter().map(|&v| germ_coordinate(Germ::Legendre, v)));
    }
    let t = std::time::Instant::now();
    let fit = fit_pce("y", &xi, &[Germ::Legendre; 3], &y, &PceOptions::default()).unwrap();
    let dt = t.elapsed();
    let s = fit.indices();
    println!("n {n} seed {seed}: {:.3} s, degree {}, {} of {} terms, LOO {:.3e}", dt.as_secs_f64(), fit.degree, fit.terms.len(), fit.candidates, fit.loo_error);
    println!("tried {:?}", fit.tried);
    println!("S1 {:?}\nST {:?}", s.s1, s.st);
}
