//! Plan a small study from a spec, run it into a temporary directory with the library's one
//! entry point ([`hydrosweep::Study`]), and read the runs back with the library's reader:
//! `cargo run --release --example run_study`. `tests/study_api.rs` runs [`run`] in the suite.

use hydrosweep::analyze::load::read_runs;
use hydrosweep::runner::Progress;
use hydrosweep::Study;

/// Three hoists of the paper cylinder (H = 2, 5, 8 m) and one lowering from H = 5 m.
pub const SPEC: &str = r#"
name = "example"

[[grid]]
direction = ["hoist"]
H = [2, 5, 8]

[[grid]]
direction = ["lower"]
H = [5]
"#;

/// Run [`SPEC`] and return each run's (run_id, f_d_lin, f_sim, x_amplitude), in run_id order.
pub fn run() -> Result<Vec<(u64, f64, f64, f64)>, hydrosweep::Error> {
    let dir = tempfile::tempdir().map_err(|e| hydrosweep::Error::io(std::env::temp_dir(), e))?;
    let out = dir.path().join("example");
    let summary = Study::from_spec_text(SPEC, "example.toml")?.threads(1).progress(Progress::Quiet).run(&out)?;
    assert_eq!(summary.runs_done, 4);
    let names = ["f_d_lin", "f_sim", "x_amplitude"].map(String::from);
    let runs = read_runs(&out, &names)?;
    let col = |n: &str| runs.output(n).expect("a requested column");
    let (f_d_lin, f_sim, x_amplitude) = (col("f_d_lin"), col("f_sim"), col("x_amplitude"));
    Ok((0..runs.len()).map(|i| (runs.run_id[i], f_d_lin[i], f_sim[i], x_amplitude[i])).collect())
}

#[allow(dead_code)] // the test includes this file for `run`
fn main() -> Result<(), hydrosweep::Error> {
    println!("{:>6}  {:>10}  {:>10}  {:>14}", "run_id", "f_d_lin Hz", "f_sim Hz", "x_amplitude mm");
    for (id, f_lin, f_sim, x) in run()? {
        println!("{id:>6}  {f_lin:>10.4}  {f_sim:>10.4}  {:>14.4}", x * 1e3);
    }
    Ok(())
}
