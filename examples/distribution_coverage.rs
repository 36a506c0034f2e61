//! Coverage of the distribution intervals (`sensitivity::distribution`) on Ishigami, against a
//! brute-force Monte Carlo reference:
//! `cargo run --release --example distribution_coverage -- [N] [SEEDS] [REF_POINTS]`
//! (defaults 1024, 100, 10^7). Prints, per statistic, the share of seeds whose nominal 95 %
//! interval covers the reference and the mean half-width over 1.96 x RMSE, for independent
//! uniform points (the independent-draw intervals), for one scrambled Sobol' sequence (a PCE
//! design; the same intervals) and for the A rows of a Saltelli design with R = 8 replicates
//! and for a `method = "pce"` design with R = 8 (the replicate intervals `analyze` uses there).
use hydrosweep::sensitivity::distribution::{distribution, distribution_replicated, ExceedSide};
use hydrosweep::sensitivity::{SobolDesign, SobolSequence};
use std::f64::consts::PI;

fn ishigami(u: &[f64]) -> f64 {
    let x: Vec<f64> = u.iter().map(|&v| -PI + 2.0 * PI * v).collect();
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

/// splitmix64 → uniform (0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

const LIMITS: [(f64, ExceedSide); 2] = [(10.0, ExceedSide::Above), (-2.0, ExceedSide::Below)];

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n: usize = a.get(1).map_or(1024, |s| s.parse().unwrap());
    let seeds: u64 = a.get(2).map_or(100, |s| s.parse().unwrap());
    let m: usize = a.get(3).map_or(10_000_000, |s| s.parse().unwrap());
    // Reference: m independent points (mean and sd are analytic).
    let mut rng = Rng(0xDEAD_BEEF);
    let big: Vec<f64> = (0..m).map(|_| ishigami(&[rng.next(), rng.next(), rng.next()])).collect();
    let truth = distribution("y", &big, 0.95, &LIMITS).unwrap();
    drop(big);
    let var = 49.0 / 8.0 + 0.1 * PI.powi(4) / 5.0 + 0.01 * PI.powi(8) / 18.0 + 0.5;
    let reference = |stat: &str, i: usize| -> f64 {
        match stat {
            "mean" => 3.5,
            "sd" => var.sqrt(),
            _ => truth[i].value,
        }
    };
    for (label, mode) in [("independent uniform points", 0), ("one scrambled Sobol' sequence", 1), ("Saltelli A rows, R = 8 replicates", 2), ("PCE design, R = 8 replicates", 3)] {
        let mut hits = vec![0u32; truth.len()];
        let mut width = vec![0.0; truth.len()];
        let mut sq = vec![0.0; truth.len()];
        for s in 0..seeds {
            let d = match mode {
                0 => {
                    let mut r = Rng(1000 + s);
                    let y: Vec<f64> = (0..n).map(|_| ishigami(&[r.next(), r.next(), r.next()])).collect();
                    distribution("y", &y, 0.95, &LIMITS).unwrap()
                }
                1 => {
                    let seq = SobolSequence::new(3, 1000 + s).unwrap();
                    let mut u = [0.0; 3];
                    let y: Vec<f64> = (0..n as u64).map(|i| {
                        seq.point(i, &mut u);
                        ishigami(&u)
                    }).collect();
                    distribution("y", &y, 0.95, &LIMITS).unwrap()
                }
                3 => {
                    let des = hydrosweep::study::pce::PceSample::with_replicates(3, n as u64, 1000 + s, 8).unwrap();
                    let mut u = [0.0; 3];
                    let y: Vec<f64> = (0..n as u64).map(|j| {
                        des.row_into(j, &mut u).unwrap();
                        ishigami(&u)
                    }).collect();
                    let rep: Vec<usize> = (0..n as u64).map(|j| des.replicate(j)).collect();
                    distribution_replicated("y", &y, &rep, 8, 0.95, &LIMITS).unwrap()
                }
                _ => {
                    let des = SobolDesign::with_replicates(3, n as u64, false, 1000 + s, 8).unwrap();
                    let step = des.layout().step() as u64;
                    let mut u = [0.0; 3];
                    let y: Vec<f64> = (0..n as u64).map(|j| {
                        des.row_into(j * step, &mut u).unwrap();
                        ishigami(&u)
                    }).collect();
                    let rep: Vec<usize> = (0..n).map(|j| des.layout().replicate(j)).collect();
                    distribution_replicated("y", &y, &rep, 8, 0.95, &LIMITS).unwrap()
                }
            };
            for (i, st) in d.iter().enumerate() {
                let t = reference(st.statistic, i);
                if st.conf_low <= t && t <= st.conf_high {
                    hits[i] += 1;
                }
                width[i] += (st.conf_high - st.conf_low) / 2.0;
                sq[i] += (st.value - t).powi(2);
            }
        }
        println!("{label}: n = {n}, {seeds} seeds, reference {m} points");
        println!("{:<10} {:>10} {:>12} {:>12}", "statistic", "coverage", "reference", "hw/1.96rmse");
        for (i, st) in truth.iter().enumerate() {
            if st.statistic == "min" || st.statistic == "max" {
                continue;
            }
            let name = if st.statistic == "p_exceed" { format!("p{}{}", if st.side == Some(ExceedSide::Above) { ">" } else { "<" }, st.threshold) } else { st.statistic.to_string() };
            let rmse = (sq[i] / seeds as f64).sqrt();
            println!("{:<10} {:>9.0}% {:>12.5} {:>12.2}", name, 100.0 * hits[i] as f64 / seeds as f64, reference(st.statistic, i), width[i] / seeds as f64 / (1.96 * rmse));
        }
    }
}
