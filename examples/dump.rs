//! Every output of the bench workload on the batched path, one line per run with every float by
//! its bits (`{:?}` of RunOutput prints shortest round-trip decimals, which are exact), for
//! comparing two builds or dispatch paths: `cargo run --release --example dump -- [RUNS] [KEY=VALUE ...] > a.txt`.
use hydrosweep::bench::workload_cases;
use hydrosweep::simulate::{simulate_par, SolverSettings};

fn main() {
    let n: Option<usize> = std::env::args().nth(1).and_then(|s| s.parse().ok());
    // Further arguments: KEY=VALUE overrides of every case, as `bench --set` takes them.
    let sets: Vec<(String, String)> =
        std::env::args().skip(2).filter_map(|a| a.split_once('=').map(|(k, v)| (k.to_string(), v.to_string()))).collect();
    let cases = if sets.is_empty() { workload_cases(n) } else { hydrosweep::bench::workload_cases_with(n, &sets).expect("valid overrides") };
    let outs = simulate_par(&cases, &SolverSettings::default(), |c| c, |_, _, o| o);
    for (k, o) in outs.iter().enumerate() {
        println!("{k} {o:?}");
    }
}
