//! Every output of the bench workload on the batched path, one line per run with every float by
//! its bits (`{:?}` of RunOutput prints shortest round-trip decimals, which are exact), for
//! comparing two builds or dispatch paths: `cargo run --release --example dump -- [RUNS] > a.txt`.
use hydrosweep::bench::workload_cases;
use hydrosweep::simulate::{simulate_par, SolverSettings};

fn main() {
    let n: Option<usize> = std::env::args().nth(1).and_then(|s| s.parse().ok());
    let cases = workload_cases(n);
    let outs = simulate_par(&cases, &SolverSettings::default(), |c| c, |_, _, o| o);
    for (k, o) in outs.iter().enumerate() {
        println!("{k} {o:?}");
    }
}
