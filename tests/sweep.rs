//! Sweeps end to end: determinism across thread counts, resume after SIGKILL, refusals,
//! isolated failures, shards, faults. These run the real binary.

mod common;
use common::*;
use std::time::Duration;

/// 240 runs in 12 chunks of 20: enough part files to kill a run in the middle.
const SPEC: &str = r#"
name = "resume-test"
[base]
t_end = 8.0
[[grid]]
direction = ["hoist", "lower"]
H = { linspace = [2.0, 8.0, 20] }
oil = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"]
k_l = [0.5, 1.5]
[output]
chunk_runs = 20
"#;

#[test]
fn identical_data_on_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    let o = run(&["run", spec.to_str().unwrap(), "--out", a.to_str().unwrap(), "--threads", "1", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["run", spec.to_str().unwrap(), "--out", b.to_str().unwrap(), "--threads", "2", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let (ra, rb) = (rows(&a, "runs"), rows(&b, "runs"));
    assert_eq!(ra.len(), 240);
    assert_eq!(ra, rb);
    // One row per run_id, ordered within and across files.
    let ids: Vec<u64> = ra.iter().map(|r| r[col("run_id")].parse().unwrap()).collect();
    assert_eq!(ids, (0..240).collect::<Vec<u64>>());
    assert_eq!(parts(&a, "runs").len(), 12);
}

/// A small deterministic generator for the kill moments (no extra crate).
fn lcg(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    *seed >> 33
}

/// 4,800 runs in 48 chunks of 100: long enough to be killed many times.
const LONG_SPEC: &str = r#"
name = "resume-long"
[base]
t_end = 8.0
[[grid]]
direction = ["hoist", "lower"]
H = { linspace = [2.0, 8.0, 400] }
oil = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"]
k_l = [0.5, 1.5]
[output]
chunk_runs = 100
"#;

#[test]
fn resume_after_sigkill_gives_the_uninterrupted_dataset() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", LONG_SPEC);
    let reference = d.path().join("ref");
    let start = std::time::Instant::now();
    let o = run(&["run", spec.to_str().unwrap(), "--out", reference.to_str().unwrap(), "--quiet", "--threads", "2"]);
    let wall_ms = start.elapsed().as_millis() as u64;
    assert!(o.status.success(), "{}", text(&o));
    let want = rows(&reference, "runs");
    assert_eq!(want.len(), 4800);

    let out = d.path().join("killed");
    let mut seed = 0x5eed_u64;
    let mut kills = 0;
    for attempt in 0..60 {
        let mut args = vec!["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"];
        if attempt > 0 {
            args.push("--resume");
        }
        let mut child = bin().args(&args).spawn().unwrap();
        // A random moment between 2.5 % and 15 % of the uninterrupted wall time, so that every
        // attempt is likely to be killed mid-way and the run needs several resumes.
        let wait_ms = wall_ms / 40 + lcg(&mut seed) % (wall_ms / 8).max(1);
        std::thread::sleep(Duration::from_millis(wait_ms));
        match child.try_wait().unwrap() {
            Some(status) => {
                assert!(status.success(), "attempt {attempt} failed");
                break;
            }
            None => {
                child.kill().unwrap(); // SIGKILL
                child.wait().unwrap();
                kills += 1;
                // Whatever is visible under runs/ is complete and readable.
                let partial = rows(&out, "runs");
                assert!(partial.len() <= 4800);
                for p in parts(&out, "runs") {
                    assert!(p.file_name().unwrap().to_string_lossy().starts_with("part-"), "{p:?}");
                }
            }
        }
    }
    assert!(kills >= 2, "the run was never interrupted ({kills} kills): make the sweep longer");
    // One more --resume on a complete dataset does nothing and succeeds.
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), want, "resumed dataset differs after {kills} kills");
    let st = run(&["status", out.to_str().unwrap()]);
    assert!(st.status.success(), "{}", text(&st));
}

#[test]
fn refusals_protect_existing_data() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let other = write_spec(d.path(), "o.toml", &SPEC.replace("t_end = 8.0", "t_end = 9.0"));
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let before = rows(&out, "runs");
    // Without --resume: refused.
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--resume"), "{}", text(&o));
    // A different spec: refused even with --resume, naming both hashes.
    let o = run(&["run", other.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("different spec") && text(&o).contains("--force"), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), before);
    // With --force the old dataset is replaced.
    let o = run(&["run", other.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    let after = rows(&out, "runs");
    assert_eq!(after.len(), 240);
    assert_eq!(after[0][col("t_end")], format!("{:016x}", 9.0f64.to_bits()));
    // A non-empty directory that is not a dataset: refused.
    let junk = d.path().join("junk");
    std::fs::create_dir(&junk).unwrap();
    std::fs::write(junk.join("notes.txt"), "mine").unwrap();
    let o = run(&["run", spec.to_str().unwrap(), "--out", junk.to_str().unwrap(), "--quiet", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(std::fs::read_dir(&junk).unwrap().count(), 1);
}

#[test]
fn failing_runs_become_rows_and_the_sweep_goes_on() {
    let d = tempfile::tempdir().unwrap();
    // Block 0: a fast hoist stopping 1 cm below the top on a soft oil (E = 1 MPa) collapses the
    // upper chamber. Block 1: two ordinary runs. Block 2: a 400 s record needs far more steps
    // than the max-steps guard allows.
    let spec = write_spec(
        d.path(),
        "f.toml",
        r#"
name = "failures"
[base]
direction = "hoist"
[[grid]]
H = [9.0]
speed = [0.198]
dead_length = [0.001]
bulk_modulus = [1.0e6]
[[grid]]
H = [2.0, 5.0]
[[grid]]
H = [3.0]
t_end = [400.0]
[[grid]]
H = [7.0]
[solver]
max_steps = 5000
"#,
    );
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let r = rows(&out, "runs");
    assert_eq!(r.len(), 5);
    let status: Vec<&str> = r.iter().map(|row| row[col("status")].as_str()).collect();
    let message: Vec<&str> = r.iter().map(|row| row[col("message")].as_str()).collect();
    assert_eq!(status, ["failed", "ok", "ok", "failed", "ok"], "{message:?}");
    assert!(message[0].contains("upper chamber volume"), "{message:?}");
    assert!(message[3].contains("max-steps"), "{message:?}");
    assert_eq!(message[1], "");
    let nan = format!("{:016x}", f64::NAN.to_bits());
    assert_eq!(r[0][col("f_sim")], nan);
    assert!(text(&o).contains("failures: 2"), "{}", text(&o));
    let st = run(&["status", out.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&st.stdout).lines().any(|l| l.trim_start().starts_with("all") && l.split_whitespace().nth(3) == Some("2")), "{}", text(&st));
}

#[test]
fn four_shards_make_the_single_process_dataset() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let single = d.path().join("single");
    let o = run(&["run", spec.to_str().unwrap(), "--out", single.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let shared = d.path().join("shared");
    let children: Vec<_> = (0..4)
        .map(|i| {
            let s = format!("{i}/4");
            bin().args(["run", spec.to_str().unwrap(), "--out", shared.to_str().unwrap(), "--quiet", "--threads", "1", "--shard", &s, "--resume"]).spawn().unwrap()
        })
        .collect();
    // (Status on an incomplete dataset is checked below, on the half-run one.)
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    assert_eq!(rows(&shared, "runs"), rows(&single, "runs"));
    let st = run(&["status", shared.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(0), "{}", text(&st));
    let report = String::from_utf8_lossy(&st.stdout).to_string();
    assert!(report.contains("3/4"), "{report}");

    // Only shards 0 and 2 of a fresh dataset: status names the missing runs, exits non-zero.
    let half = d.path().join("half");
    for s in ["0/4", "2/4"] {
        let o = run(&["run", spec.to_str().unwrap(), "--out", half.to_str().unwrap(), "--quiet", "--shard", s, "--resume"]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let st = run(&["status", half.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(3), "{}", text(&st));
    // Chunks 0..12 round-robin over 4 shards: shards 1 and 3 own 3 chunks of 20 runs each.
    let out = String::from_utf8_lossy(&st.stdout).to_string();
    assert!(out.lines().any(|l| l.trim_start().starts_with("all") && l.split_whitespace().last() == Some("120")), "{out}");
}

#[test]
fn shard_auto_reads_the_scheduler() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let out = d.path().join("o");
    // Slurm: --array=0-3, task 1 → shard 1/4 (more Slurm cases in tests/cluster.rs).
    let o = bin()
        .args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--shard", "auto"])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "4")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let names: Vec<String> = parts(&out, "runs").iter().map(|p| p.file_name().unwrap().to_string_lossy().into()).collect();
    assert_eq!(names, ["part-000000001.parquet", "part-000000005.parquet", "part-000000009.parquet"]);
    // Kubernetes Indexed Job: index 3 of --shards 4.
    let o = bin()
        .args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--shard", "auto", "--shards", "4", "--resume"])
        .env("JOB_COMPLETION_INDEX", "3")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(parts(&out, "runs").len(), 6);
    // Without --shards under Kubernetes: exit 2 naming the flag.
    let o = bin()
        .args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--shard", "auto", "--resume"])
        .env("JOB_COMPLETION_INDEX", "3")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--shards"));
    for bad in ["4/4", "x/2", "1-2", "0/0"] {
        let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--shard", bad, "--resume"]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", text(&o));
        assert!(text(&o).contains("--shard"), "{bad}: {}", text(&o));
    }
}

#[test]
fn bad_spec_writes_nothing_and_output_stays_under_out() {
    let d = tempfile::tempdir().unwrap();
    let bad = write_spec(d.path(), "bad.toml", "name = \"x\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\nrod = [0.4]\n");
    let out = d.path().join("out");
    let o = bin().current_dir(d.path()).args(["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:5") && err.contains("rod"), "{err}");
    assert!(!out.exists());
    // A good run leaves nothing outside --out.
    let good = write_spec(d.path(), "good.toml", "name = \"g\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\n");
    let o = bin().current_dir(d.path()).args(["run", good.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let mut names: Vec<String> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    names.sort();
    assert_eq!(names, ["bad.toml", "good.toml", "out"]);
    let mut inside: Vec<String> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    inside.sort();
    assert_eq!(inside, [".tmp", "hydrosweep.json", "runs"]);
    // The process's private temporary directory is gone once it finished.
    assert_eq!(std::fs::read_dir(out.join(".tmp")).unwrap().count(), 0);
}

#[test]
fn too_fine_sampling_is_refused_before_anything_is_written() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "ts.toml", "name = \"ts\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\nt_end = [15.0, 60.0]\n[output]\ntimeseries = true\nsample_dt = 1e-6\n");
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // 60 s / 1e-6 s = 6e7 samples > 1e7: the message names the line, the key and the bound.
    assert!(text(&o).contains("ts.toml:8") && text(&o).contains("output.sample_dt") && text(&o).contains("sample_dt ≥ 0.000006"), "{}", text(&o));
    assert!(!out.exists());
    // --out naming a file is a bad flag, also exit 2.
    let good = write_spec(d.path(), "good.toml", "name = \"g\"\n[[grid]]\nH = [5.0]\ndirection = [\"hoist\"]\n");
    let file = d.path().join("f");
    std::fs::write(&file, "x").unwrap();
    let o = run(&["run", good.to_str().unwrap(), "--out", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--out"), "{}", text(&o));
}

#[test]
fn unwritable_output_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let file = d.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("a-file"), "{}", text(&o));
    assert!(!text(&o).contains("panicked"));
}

#[test]
fn full_disk_keeps_completed_parts() {
    // A 600 kB tmpfs fills up part-way through a time-series sweep. Needs mount rights (root in
    // CI); where mounting is not allowed the test says so and checks nothing else.
    let d = tempfile::tempdir().unwrap();
    let mnt = d.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let ok = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=600k", "tmpfs", mnt.to_str().unwrap()])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        eprintln!("full_disk_keeps_completed_parts: cannot mount a tmpfs here; not checked");
        return;
    }
    struct Unmount(std::path::PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(mnt.clone());
    let spec = write_spec(d.path(), "ts.toml", &format!("{SPEC}timeseries = true\nsample_dt = 0.001\n").replace("chunk_runs = 20", "chunk_runs = 2"));
    let out = mnt.join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).to_lowercase().contains("no space left"), "{}", text(&o));
    // Every part that is there is complete.
    let r = rows(&out, "runs");
    assert!(r.len() % 2 == 0);
    let _ = rows(&out, "timeseries");
}
