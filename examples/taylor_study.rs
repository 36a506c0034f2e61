//! Accuracy of the batched and single paths on the whole bench workload against the rtol 1e-12
//! DOP853 reference, with the steps per transient (issue #12).
//! `cargo run --release --example taylor_study -- [STRIDE]`
use hydrosweep::bench::{accuracy, accuracy_batched, workload_cases};
use hydrosweep::simulate::{MethodKind, SolverSettings};

fn main() {
    let stride: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let cases = workload_cases(None);
    let s = SolverSettings::default();
    let r = SolverSettings::reference(MethodKind::Dop853);
    let b = accuracy_batched(&cases, &s, &r, stride);
    println!("batched {b:?} within {}", b.within_bounds());
    let sub: Vec<_> = cases.iter().step_by(stride).cloned().collect();
    let a = accuracy(&sub, &s, &r);
    println!("single  {a:?} within {}", a.within_bounds());
}
