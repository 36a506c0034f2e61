//! A grid extended with `--resume` (values added to axes): only the new runs are simulated,
//! the earlier runs are carried over under their new run_ids, and the dataset is laid out as a
//! fresh run of the larger spec. These run the real binary.

mod common;
use common::*;
use std::collections::HashMap;
use std::path::Path;

const A: &str = r#"
name = "extend"
[base]
t_end = 8.0
[[grid]]
direction = ["hoist", "lower"]
H = [2.0, 5.0, 8.0]
k_l = [1.0]
[output]
chunk_runs = 4
"#;

/// The input columns of a row (every key of the key table): a run's identity.
fn case_of(row: &[String]) -> Vec<String> {
    hydrosweep::model::KEYS.iter().map(|k| row[col(k.key)].clone()).collect()
}

fn f64_of(cell: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(cell, 16).unwrap())
}

fn go(args: &[&str]) -> std::process::Output {
    let o = run(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    o
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn adding_values_to_grid_axes_computes_only_the_new_runs() {
    let d = tempfile::tempdir().unwrap();
    let (out, fresh) = (d.path().join("out"), d.path().join("fresh"));
    let a = write_spec(d.path(), "a.toml", A);
    // A value between the old ones on H, and a second k_l: 16 runs, 6 of them already there,
    // and every old run gets a new run_id.
    let b = write_spec(d.path(), "b.toml", &A.replace("[2.0, 5.0, 8.0]", "[2.0, 3.5, 5.0, 8.0]").replace("k_l = [1.0]", "k_l = [1.0, 1.5]"));
    go(&["run", s(&a), "--out", s(&out), "--quiet"]);
    let old = rows(&out, "runs");
    assert_eq!(old.len(), 6);

    // Without --resume: refused, and the message says that --resume would keep the 6 runs.
    let o = run(&["run", s(&b), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("contains all 6 of its runs: --resume keeps them"), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), old, "a refusal changes nothing");

    let o = go(&["run", s(&b), "--out", s(&out), "--resume"]);
    assert!(text(&o).contains("runs: 10 done (0 already present, 6 kept from the earlier plan, 16 in the plan)"), "{}", text(&o));
    assert!(!out.join(".previous").exists(), "the earlier dataset is removed once the extension is complete");

    go(&["run", s(&b), "--out", s(&fresh), "--quiet"]);
    let (ext, new) = (rows(&out, "runs"), rows(&fresh, "runs"));
    assert_eq!(ext.len(), 16);
    // Laid out as a fresh run of the larger spec: the same run_ids for the same cases, in order,
    // in the same part files.
    assert_eq!(parts(&out, "runs").len(), parts(&fresh, "runs").len());
    for (e, f) in ext.iter().zip(&new) {
        assert_eq!(e[col("run_id")], f[col("run_id")]);
        assert_eq!(case_of(e), case_of(f));
    }
    // The kept runs are the earlier rows, value for value, under their new run_id.
    let by_case: HashMap<Vec<String>, &Vec<String>> = old.iter().map(|r| (case_of(r), r)).collect();
    let mut kept = 0;
    for e in &ext {
        if let Some(o) = by_case.get(&case_of(e)) {
            kept += 1;
            for (i, (x, y)) in e.iter().zip(o.iter()).enumerate() {
                if i != col("run_id") {
                    assert_eq!(x, y, "column {i} of a kept run changed");
                }
            }
        }
        // Every run, kept or new, agrees with the fresh dataset within the solver's accuracy
        // (the SIMD lanes share a step size, so the last bits depend on a run's batch mates).
        let f = &new[e[col("run_id")].parse::<usize>().unwrap()];
        for c in ["f_sim", "x_amplitude", "f_d_lin"] {
            let (x, y) = (f64_of(&e[col(c)]), f64_of(&f[col(c)]));
            assert!((x - y).abs() <= 1e-6 * y.abs(), "{c}: {x} vs {y}");
        }
    }
    assert_eq!(kept, 6);

    // Resuming again: complete.
    let o = go(&["run", s(&b), "--out", s(&out), "--resume"]);
    assert!(text(&o).contains("runs: 0 done (16 already present"), "{}", text(&o));

    // A plan that drops an earlier run is not an extension.
    let c = write_spec(d.path(), "c.toml", &std::fs::read_to_string(&b).unwrap().replace("3.5, 5.0, 8.0]", "3.5, 5.0]"));
    let o = run(&["run", s(&c), "--out", s(&out), "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("4 of its 16 runs are not in this spec's plan"), "{}", text(&o));
    // Different solver settings: nothing carries over.
    let e = write_spec(d.path(), "e.toml", &format!("{}\n[solver]\nrtol = 1e-9\n", std::fs::read_to_string(&b).unwrap()));
    let o = run(&["run", s(&e), "--out", s(&out), "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("the solver settings differ"), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), ext);
    // --force discards, even with --resume: everything is computed again, nothing kept.
    let f = write_spec(d.path(), "f.toml", &std::fs::read_to_string(&b).unwrap().replace("k_l = [1.0, 1.5]", "k_l = [1.0, 1.5, 2.0]"));
    let o = go(&["run", s(&f), "--out", s(&out), "--resume", "--force"]);
    assert!(text(&o).contains("runs: 24 done (0 already present, 24 in the plan)"), "{}", text(&o));
    assert!(!out.join(".previous").exists());
    assert_eq!(rows(&out, "runs").len(), 24);
}

#[test]
#[cfg_attr(not(feature = "fault-injection"), ignore = "needs the fault-injection hook: cargo test --features fault-injection (scripts/test-all)")]
fn an_interrupted_extension_with_time_series_resumes_to_the_fresh_dataset() {
    let d = tempfile::tempdir().unwrap();
    let spec = |h: &str| A.replace("[2.0, 5.0, 8.0]", h).replace("chunk_runs = 4", "chunk_runs = 2\ntimeseries = true\nsample_dt = 0.01");
    let a = write_spec(d.path(), "a.toml", &spec("[2.0, 5.0, 8.0]"));
    let b = write_spec(d.path(), "b.toml", &spec("[2.0, 3.5, 5.0, 8.0]"));
    let (out, fresh) = (d.path().join("out"), d.path().join("fresh"));
    go(&["run", s(&a), "--out", s(&out), "--quiet"]);

    // An extension is one process's job.
    let o = run(&["run", s(&b), "--out", s(&out), "--resume", "--shard", "0/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--shard"), "{}", text(&o));

    // Killed in the middle of the extension (after chunk 1's time series, before its runs).
    let o = bin()
        .args(["run", s(&b), "--out", s(&out), "--resume", "--quiet"])
        .env("HYDROSWEEP_FAULT", "after_timeseries_rename:1")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(out.join(".previous/hydrosweep.json").exists());
    let st = run(&["status", s(&out)]);
    assert!(text(&st).contains("an extension to a larger plan is under way"), "{}", text(&st));
    assert!(text(&st).contains("8             2           0             6"), "the new plan's 8 runs, 2 of them written: {}", text(&st));

    let o = go(&["run", s(&b), "--out", s(&out), "--resume"]);
    assert!(text(&o).contains("kept from the earlier plan"), "{}", text(&o));
    assert!(!out.join(".previous").exists());
    go(&["run", s(&b), "--out", s(&fresh), "--quiet"]);
    // With time series every run is integrated on its own, so the extended dataset is the
    // fresh one bit for bit: the runs and every sample.
    assert_eq!(rows(&out, "runs"), rows(&fresh, "runs"));
    assert_eq!(rows(&out, "timeseries"), rows(&fresh, "timeseries"));
    let st = go(&["status", s(&out)]);
    assert!(!text(&st).contains("under way"), "{}", text(&st));
}
