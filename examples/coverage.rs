//! Measured coverage of the Sobol' intervals (randomized QMC, Student t over R replicates) on
//! Ishigami and the 8-factor Sobol' G, with their analytic indices.
//!
//!     cargo run --release --example coverage -- [SEEDS] [R]
//!
//! (default 200 seeds, R = 8.) For N = 256, 1024 and 8192 base points it prints, per index and
//! factor, the share of seeds whose nominal 95 % interval covers the analytic value, the RMSE
//! of the estimate and the mean half-width relative to 1.96 × RMSE, then the pooled figures.

use hydrosweep::sensitivity::coverage::{measure, TestFunction};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(200);
    let reps: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(8);
    let z = 1.959963984540054;
    println!("function   N     R  index factor  truth      coverage  rmse       half/1.96rmse");
    for f in [TestFunction::Ishigami, TestFunction::g8()] {
        for n in [256u64, 1024, 8192] {
            let c = measure(&f, n, reps, seeds, 0.95)?;
            for ic in &c.per_index {
                println!(
                    "{:<10} {:<5} {:<2} {:<5} x{:<5} {:<10.5} {:<9.3} {:<10.3e} {:.2}",
                    c.function,
                    n,
                    reps,
                    ic.index,
                    ic.factor + 1,
                    ic.truth,
                    ic.coverage,
                    ic.rmse,
                    ic.width_ratio(z)
                );
            }
            println!(
                "{:<10} {:<5} {:<2} pooled over {} seeds x {} intervals: coverage {:.3}, mean half-width / (1.96 rmse) {:.2}",
                c.function,
                n,
                reps,
                seeds,
                c.per_index.len(),
                c.pooled(),
                c.mean_width_ratio(z)
            );
        }
    }
    Ok(())
}
