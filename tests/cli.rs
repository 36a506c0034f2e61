//! The binary: `case` output, and exit code 2 with the parameter named for every bad input.

use std::process::Command;

fn hydrosweep(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hydrosweep")).args(args).output().expect("binary runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

#[test]
fn case_prints_the_paper_frequency() {
    let (code, out, err) = hydrosweep(&["case", "--H", "5", "--direction", "hoist"]);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().find(|l| l.starts_with("f_d_lin")).expect("f_d_lin row");
    let f: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!((f - 3.72).abs() < 0.005, "{line}");
    assert!(line.trim_end().ends_with("Hz"));
    for col in hydrosweep::dataset::columns() {
        assert!(out.lines().any(|l| l.split_whitespace().next() == Some(col.name)), "missing column {}", col.name);
    }
}

#[test]
fn case_json_and_timeseries() {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.parquet");
    let (code, out, err) = hydrosweep(&[
        "case", "--H", "2", "--direction", "lower", "--oil", "Skydrol LD-4", "--json", "--timeseries",
        ts.to_str().unwrap(), "--sample-dt", "0.01",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["oil"], "Skydrol LD-4");
    assert_eq!(v["status"], "ok");
    // Lowering to H = 2 m on Skydrol LD-4: f_sim ≈ 5.2 Hz, at the linear prediction to within
    // 1e-4 (measured ≤ 6e-6 on the paper cases, see tests/physics.rs).
    let (f_sim, f_d) = (v["f_sim"].as_f64().unwrap(), v["f_d_lin"].as_f64().unwrap());
    assert!((f_sim / f_d - 1.0).abs() < 1e-4, "f_sim {f_sim} vs f_d_lin {f_d}");
    let file = std::fs::File::open(&ts).unwrap();
    let reader = parquet::file::reader::SerializedFileReader::new(file).unwrap();
    use parquet::file::reader::FileReader;
    // t = 0, 0.01, ..., 15: 1501 samples.
    assert_eq!(reader.metadata().file_metadata().num_rows(), 1501);
}

#[test]
fn bad_inputs_exit_2_naming_the_parameter() {
    let cases: &[(&[&str], &str)] = &[
        (&["--H", "11", "--direction", "hoist"], "`H`"),
        (&["--H", "-1", "--direction", "lower"], "`H`"),
        (&["--H", "5", "--direction", "hoist", "--set", "rod=0.35"], "`rod`"),
        (&["--H", "9.9", "--direction", "hoist"], "x_nominal"),
        (&["--H", "5", "--direction", "hoist", "--set", "t_ramp=3"], "`t_ramp`"),
        (&["--H", "5", "--direction", "hoist", "--set", "t_end=4"], "`t_end`"),
        (&["--H", "5", "--direction", "hoist", "--set", "mass=-5"], "`mass`"),
        (&["--H", "5", "--direction", "hoist", "--set", "bore=0"], "`bore`"),
        (&["--H", "5", "--direction", "hoist", "--set", "speed=0"], "`speed`"),
        (&["--H", "5", "--direction", "hoist", "--set", "bulk_modulus=0"], "`bulk_modulus`"),
        (&["--H", "5", "--direction", "hoist", "--set", "viscosity_cst=-1"], "`viscosity_cst`"),
        (&["--H", "5", "--direction", "hoist", "--set", "mass=NaN"], "`mass`"),
        (&["--H", "5", "--direction", "hoist", "--set", "g=inf"], "`g`"),
        (&["--H", "NaN", "--direction", "hoist"], "`H`"),
        (&["--H", "5", "--direction", "hoist", "--oil", "Castrol"], "Skydrol LD-4"),
        (&["--H", "5", "--direction", "up"], "`direction`"),
        (&["--H", "5", "--direction", "hoist", "--set", "bor=0.3"], "did you mean `bore`"),
        (&["--H", "5", "--direction", "hoist", "--set", "bore"], "--set"),
        (&["--H", "5", "--direction", "hoist", "--rtol", "0"], "--rtol"),
        (&["--H", "5", "--direction", "hoist", "--method", "euler"], "--method"),
    ];
    for (args, needle) in cases {
        let mut all = vec!["case"];
        all.extend_from_slice(args);
        let (code, out, err) = hydrosweep(&all);
        assert_eq!(code, 2, "{args:?}: stdout {out} stderr {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?} printed {out}");
    }
}

#[test]
fn plan_describes_the_spec_and_estimates_the_time() {
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/paper.toml");
    let (code, out, err) = hydrosweep(&["plan", paper, "--threads", "2"]);
    assert_eq!(code, 0, "{err}");
    for needle in [
        "spec: paper (",
        "runs: 18 valid of 18 points in 2 blocks",
        "invalid points: none",
        "grid[0] (line 10): 9 points = 1 x 3 x 3, run_id 0..=8",
        "grid[1] (line 16): 9 points = 1 x 3 x 3, run_id 9..=17",
        "H          3 values: 10, 5, 2",
        "output: timeseries = true, sample_dt = 0.001 s",
        "(calibrated on 18 runs, time series sampled and written)",
        "on 2 threads",
        // 15 s at 1 ms: samples at 0, 1 ms, ..., 15 s.
        "time series: about 15001 samples per run",
    ] {
        assert!(out.contains(needle), "missing {needle:?} in:\n{out}");
    }
    let sha = out.lines().find_map(|l| l.strip_prefix("sha256: ")).expect("sha256 line");
    assert_eq!(sha.len(), 64);
    let est: f64 = out.lines().find_map(|l| l.strip_prefix("estimate: ")).and_then(|l| l.split_whitespace().next()).unwrap().parse().unwrap();
    assert!(est > 0.0 && est < 1e3, "{est} ms per run");
    // The size estimate: 18 runs x 15,001 samples x ~35 B (measured 9.4 MB on disk); within 2x.
    let mb: f64 = out.lines().find_map(|l| l.strip_prefix("dataset size: about ")).and_then(|l| l.strip_suffix(" MB")).expect("size line").parse().unwrap();
    assert!(mb > 4.7 && mb < 19.0, "{mb} MB");
    // Bad input: exit 2, nothing on stdout.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\nrod = [0.4]\n").unwrap();
    let (code, out, err) = hydrosweep(&["plan", bad.to_str().unwrap()]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("bad.toml:5") && err.contains("rod"), "{err}");
    assert!(out.is_empty());
    let (code, _, err) = hydrosweep(&["plan", paper, "--threads", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--threads"), "{err}");
}

#[test]
fn bench_reports_both_passes_with_the_same_work() {
    let (code, out, err) = hydrosweep(&["bench", "--runs", "64", "--repeat", "1", "--threads", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("workload: 64 transients"), "{out}");
    assert!(out.contains("method taylor rtol 2e-8; median of 1"), "{out}");
    // "threads   N:  <rate> transients/s  <rhs> RHS/s  <steps> steps/transient  <rej> rejected/transient  <s> s  failures F"
    let pass = |n: &str| -> Vec<String> {
        let line = out.lines().find(|l| l.split(':').next().map(str::split_whitespace).map(|mut w| (w.next(), w.next()) == (Some("threads"), Some(n))).unwrap_or(false));
        line.unwrap_or_else(|| panic!("no line for {n} threads in:\n{out}")).split_whitespace().map(String::from).collect()
    };
    let (one, two) = (pass("1"), pass("2"));
    for p in [&one, &two] {
        assert_eq!(p[3], "transients/s", "{p:?}");
        assert!(p[2].parse::<f64>().unwrap() > 0.0, "{p:?}");
        assert_eq!(p[p.len() - 2..], ["failures", "0"], "{p:?}");
    }
    // The batches depend only on the case order: both passes do exactly the same steps.
    assert_eq!((&one[6], &one[8]), (&two[6], &two[8]), "steps and rejections per transient differ between 1 and 2 threads");
    let steps: f64 = one[6].parse().unwrap();
    assert!(steps > 100.0 && steps < 10_000.0, "{steps} steps per transient");
    assert!(out.lines().any(|l| l.starts_with("scaling: ") && l.ends_with("x on 2 threads")), "{out}");
    for bad in [&["bench", "--runs", "0"][..], &["bench", "--threads", "0"], &["bench", "--rtol", "2"]] {
        let (code, out, err) = hydrosweep(bad);
        assert_eq!(code, 2, "{bad:?}: {out}{err}");
        assert!(err.contains(bad[1]), "{bad:?}: {err}");
    }
}

#[test]
fn bench_set_overrides_every_case_and_names_a_bad_one() {
    let (code, out, err) = hydrosweep(&["bench", "--runs", "8", "--repeat", "1", "--threads", "1"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.lines().next().unwrap().contains("; terms: none (the paper model); method"), "{out}");
    let steps = |out: &str| -> f64 {
        let line = out.lines().find(|l| l.starts_with("threads   1:")).unwrap_or_else(|| panic!("{out}"));
        line.split_whitespace().nth(6).unwrap().parse().unwrap()
    };
    let paper = steps(&out);
    let args = ["bench", "--runs", "8", "--repeat", "1", "--threads", "1", "--set", "friction_coulomb=5000", "--set", "air_fraction=0.005"];
    let (code, out, err) = hydrosweep(&args);
    assert_eq!(code, 0, "{err}");
    let first = out.lines().next().unwrap();
    assert!(first.contains("; terms: air, friction (--set friction_coulomb=5000 air_fraction=0.005); method"), "{out}");
    assert!(out.contains("failures 0"), "{out}");
    // The overrides reached the simulations: another step sequence.
    assert_ne!(steps(&out), paper, "{out}");
    for (kv, names) in [
        ("frction_coulomb=5", &["frction_coulomb", "did you mean `friction_coulomb`"][..]),
        ("friction_coulomb=-1", &["friction_coulomb", "[0, inf)"]),
        ("air_fraction=abc", &["air_fraction", "not a number"]),
        ("bore=0.15", &["bore=0.15", "`rod`", "bench case"]),
        ("hold=vented", &["hold", "rod_vented"]),
        ("nokv", &["KEY=VALUE"]),
    ] {
        let (code, out, err) = hydrosweep(&["bench", "--runs", "8", "--repeat", "1", "--set", kv]);
        assert_eq!(code, 2, "{kv}: {out}{err}");
        assert!(out.is_empty(), "{kv}: {out}");
        for n in names {
            assert!(err.contains("--set") && err.contains(n), "{kv}: {n} not in {err}");
        }
    }
}

/// 101,000,000 points (rod × k_l), all but 101 of them invalid (rod ≥ bore) and skipped.
const HUGE_SPEC: &str = "name = \"huge\"\nskip_invalid = true\nallow_implausible = true\n[base]\nH = 5.0\ndirection = \"hoist\"\nt_end = 6.0\n[[grid]]\nrod = { linspace = [0.2999, 10000.0, 1000000] }\nk_l = { linspace = [0.5, 1.5, 101] }\n";

#[test]
fn plans_over_the_limit_are_refused_without_yes() {
    // The limit is checked before any point is validated, so this costs nothing.
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("huge.toml");
    std::fs::write(&spec, HUGE_SPEC).unwrap();
    let out = dir.path().join("out");
    for args in [vec!["plan", spec.to_str().unwrap()], vec!["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]] {
        let (code, stdout, err) = hydrosweep(&args);
        assert_eq!(code, 2, "{args:?}: {stdout}{err}");
        assert!(err.contains("101,000,000 runs") && err.contains("100,000,000") && err.contains("--yes"), "{args:?}: {err}");
        assert!(stdout.is_empty());
    }
    assert!(!out.exists());
    // On a plan under the limit --yes changes nothing.
    let paper = concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/paper.toml");
    let (code, with, _) = hydrosweep(&["plan", paper, "--yes", "--threads", "1"]);
    let (_, without, _) = hydrosweep(&["plan", paper, "--threads", "1"]);
    assert_eq!(code, 0);
    let head = |s: &str| s.lines().take_while(|l| !l.starts_with("estimate")).collect::<Vec<_>>().join("\n");
    assert_eq!(head(&with), head(&without));
}

#[test]
#[ignore = "validates 101,000,000 points: about 30 CPU-seconds (Plan::new checks every point eagerly)"]
fn yes_accepts_a_plan_over_the_limit() {
    // `cargo test --release --test cli -- --ignored`. Of the 101,000,000 points 101 are valid,
    // so the plan is cheap once validated; `plan --yes` shows it, nothing is run.
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("huge.toml");
    std::fs::write(&spec, HUGE_SPEC).unwrap();
    let (code, out, err) = hydrosweep(&["plan", spec.to_str().unwrap(), "--yes"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("runs: 101 valid of 101,000,000 points in 1 block"), "{out}");
    assert!(out.contains("invalid points skipped (skip_invalid = true): 100,999,899"), "{out}");
}
