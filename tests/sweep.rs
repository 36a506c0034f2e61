//! Sweeps end to end: determinism across thread counts, resume after SIGKILL, refusals,
//! isolated failures, shards, faults. These run the real binary.

mod common;
use common::*;
use std::time::Duration;

/// 240 runs in 12 chunks of 20 (tests/common).
const SPEC: &str = GRID_240;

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

/// 9,600 runs in 96 chunks of 100 (the shared GRID_9600): long enough to be killed many times.
const LONG_SPEC: &str = GRID_9600;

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
    assert_eq!(want.len(), 9600);

    let out = d.path().join("killed");
    let mut seed = 0x5eed_u64;
    let mut kills = 0;
    // Kills that left a dataset part-way done (0 < parts < 96): without one, every kill may have
    // landed before the first part (slow start-up) and the test would be a plain fresh run.
    let mut mid_kills = 0;
    for attempt in 0..60 {
        let mut args = vec!["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"];
        if attempt > 0 {
            args.push("--resume");
        }
        let before = parts(&out, "runs").len();
        let mut child = bin().args(&args).spawn().unwrap();
        if attempt % 2 == 0 {
            // A random moment between 2.5 % and 15 % of the uninterrupted wall time, so that
            // every attempt is likely to be killed mid-way and the run needs several resumes.
            let wait_ms = wall_ms / 40 + lcg(&mut seed) % (wall_ms / 8).max(1);
            std::thread::sleep(Duration::from_millis(wait_ms));
        } else {
            // Whatever the start-up costs: wait for this attempt's first new part, then kill a
            // random few milliseconds later, while the next chunks are in flight.
            let deadline = std::time::Instant::now() + Duration::from_secs(60);
            while parts(&out, "runs").len() <= before && child.try_wait().unwrap().is_none() && std::time::Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(Duration::from_millis(lcg(&mut seed) % 5));
        }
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
                assert!(partial.len() <= 9600);
                let n = parts(&out, "runs").len();
                for p in parts(&out, "runs") {
                    let name = p.file_name().unwrap().to_string_lossy().to_string();
                    assert!(name.starts_with("part-"), "{p:?}");
                    assert_eq!(rows_of_file(&p), rows_of_file(&reference.join("runs").join(&name)), "{name} differs from the uninterrupted run's");
                }
                if n > 0 && n < 96 {
                    mid_kills += 1;
                }
            }
        }
    }
    assert!(kills >= 2, "the run was never interrupted ({kills} kills): make the sweep longer");
    println!("{kills} kills, {mid_kills} of them part-way");
    assert!(mid_kills >= 1, "no kill left a part-way dataset (0 < parts < 96) in {kills} kills: the resume was never exercised");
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
# a collapsing chamber needs a soft oil (1 MPa, far below any real one)
allow_implausible = true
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
max_steps = 2000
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
    // The part index (checksum records), the writers' lock files and the accuracy audit beside
    // the manifest.
    assert_eq!(inside, [".index", ".lock", ".tmp", "audit.parquet", "hydrosweep.json", "runs"]);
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
    // 60 s / 1e-6 s = 6e7 samples > 1e7: the message names the line, the key and a bound that is
    // itself accepted (60 s / 7.2e-6 s + 1 samples fit 1e7 and the default memory budget; 6e-6
    // would give 1e7 + 1).
    assert!(text(&o).contains("ts.toml:8") && text(&o).contains("output.sample_dt") && text(&o).contains("sample_dt ≥ 0.0000072"), "{}", text(&o));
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

/// 12 runs with time series in 6 chunks of 2 (tests/common).
const TS_SPEC: &str = GRID_TS_12;

/// Bytes a file occupies on a tmpfs: whole 4 kB pages.
fn pages(p: &std::path::Path) -> u64 {
    std::fs::metadata(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())).len().div_ceil(4096) * 4096
}

/// A tmpfs mounted for one test, unmounted when dropped (before its parent tempdir goes).
struct Tmpfs(std::path::PathBuf);

impl Tmpfs {
    /// Mount a tmpfs of `bytes` at `dir`, or `None` when HYDROSWEEP_TEST_NO_MOUNT=1 says this
    /// machine cannot. Without that opt-out a refused mount fails the test: CI runs as root and
    /// must run it.
    fn mount(dir: &std::path::Path, bytes: u64, test: &str) -> Option<Tmpfs> {
        if std::env::var_os("HYDROSWEEP_TEST_NO_MOUNT").is_some_and(|v| v == "1") {
            eprintln!("{test}: NOT CHECKED: HYDROSWEEP_TEST_NO_MOUNT=1 says this machine cannot mount a tmpfs");
            return None;
        }
        std::fs::create_dir_all(dir).unwrap();
        let o = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}"), "tmpfs", dir.to_str().unwrap()])
            .output();
        match o {
            Ok(o) if o.status.success() => Some(Tmpfs(dir.to_path_buf())),
            other => panic!(
                "{test}: cannot mount a {bytes}-byte tmpfs at {} ({}): this test needs mount rights (root or \
                 CAP_SYS_ADMIN, as in CI). On a machine that cannot, set HYDROSWEEP_TEST_NO_MOUNT=1 to skip it explicitly",
                dir.display(),
                match other {
                    Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_string(),
                    Err(e) => e.to_string(),
                }
            ),
        }
    }

    fn resize(&self, bytes: u64) {
        let st = std::process::Command::new("mount")
            .args(["-o", &format!("remount,size={bytes}"), self.0.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(st.success(), "remount of {} failed", self.0.display());
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn full_disk_keeps_completed_parts_and_resume_finishes() {
    // The filesystem is sized from an uninterrupted run of the same spec (the parts are
    // deterministic, bit for bit): the manifest and chunks 0 and 1 fit, and half of chunk 2.
    // Parts are written in chunk order by one writer, so exactly chunks 0 and 1 complete.
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "ts.toml", TS_SPEC);
    let reference = d.path().join("ref");
    let o = run(&["run", spec.to_str().unwrap(), "--out", reference.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let (want_runs, want_ts) = (rows(&reference, "runs"), rows(&reference, "timeseries"));
    assert_eq!((parts(&reference, "runs").len(), parts(&reference, "timeseries").len()), (6, 6));
    let chunk = |k: usize| {
        let name = format!("part-{k:09}.parquet");
        pages(&reference.join("runs").join(&name)) + pages(&reference.join("timeseries").join(&name))
    };
    let third = chunk(2);
    assert!(third >= 8 * 4096, "chunk 2 is only {third} bytes: too small to size the filesystem around");
    let size = pages(&reference.join("hydrosweep.json")) + chunk(0) + chunk(1) + third / 2;

    let Some(fs) = Tmpfs::mount(&d.path().join("small"), size, "full_disk_keeps_completed_parts_and_resume_finishes") else {
        return;
    };
    let out = fs.0.join("out");
    // The up-front check refuses a dataset larger than the free space (exit 2) ...
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("free") && text(&o).contains("--yes"), "{}", text(&o));
    // ... and with --yes the disk fills up during the run: a failure of the machine (exit 1).
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2", "--yes"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).to_lowercase().contains("no space left"), "{}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
    // Exactly the completed chunks are there, complete, readable and equal to the reference.
    let names = |sub: &str| -> Vec<String> { parts(&out, sub).iter().map(|p| p.file_name().unwrap().to_string_lossy().into()).collect() };
    let first_two = ["part-000000000.parquet", "part-000000001.parquet"];
    assert_eq!(names("runs"), first_two, "{size}-byte filesystem");
    assert_eq!(names("timeseries"), first_two, "{size}-byte filesystem");
    let per_run = want_ts.len() / want_runs.len();
    assert_eq!(rows(&out, "runs"), want_runs[..4], "the completed runs parts differ from the uninterrupted run");
    assert_eq!(rows(&out, "timeseries"), want_ts[..4 * per_run], "the completed timeseries parts differ");
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(3), "{}", text(&st));

    // Free space, resume: the dataset is the uninterrupted one.
    fs.resize(64 << 20);
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), want_runs, "resumed runs differ from the uninterrupted run");
    assert_eq!(rows(&out, "timeseries"), want_ts, "resumed time series differ from the uninterrupted run");
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(0), "{}", text(&st));
}

/// The fault hook of the runner this test needs (to be added in src/, see the test).
const FAULT_HOOK: &str = "HYDROSWEEP_FAULT";

#[test]
#[cfg_attr(not(feature = "fault-injection"), ignore = "needs the fault-injection hook: cargo test --features fault-injection (scripts/test-all)")]
fn timeseries_crash_between_the_two_renames_then_resume() {
    // WAITING ON A HOOK IN src/ (issue 13): with HYDROSWEEP_FAULT=after_timeseries_rename:K the
    // runner's writer calls std::process::abort() right after renaming chunk K's timeseries
    // part into timeseries/ and before renaming its runs part into runs/ (the writer renames
    // the timeseries part first, see src/runner.rs). Until the hook exists this test fails
    // with a message that says so.
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "ts.toml", TS_SPEC);
    let reference = d.path().join("ref");
    let o = run(&["run", spec.to_str().unwrap(), "--out", reference.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = d.path().join("crashed");
    let o = bin()
        .args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"])
        .env(FAULT_HOOK, "after_timeseries_rename:2")
        .output()
        .unwrap();
    assert!(
        !o.status.success(),
        "the run completed: the fault hook {FAULT_HOOK}=after_timeseries_rename:K is not implemented in src/runner.rs yet (issue 13)"
    );
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(o.status.signal(), Some(libc::SIGABRT), "expected an abort from the hook: {}", text(&o));
    // The crash window: chunk 2's time series is in place, its runs part is not.
    let name = |k: usize| format!("part-{k:09}.parquet");
    assert!(out.join("timeseries").join(name(2)).exists());
    assert!(!out.join("runs").join(name(2)).exists());
    let runs_names: Vec<_> = parts(&out, "runs").iter().map(|p| p.file_name().unwrap().to_string_lossy().to_string()).collect();
    assert_eq!(runs_names, [name(0), name(1)]);
    // The orphan part is complete and readable (it equals the reference's).
    assert_eq!(rows_of_file(&out.join("timeseries").join(name(2))), rows_of_file(&reference.join("timeseries").join(name(2))));
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(3), "{}", text(&st));
    // --resume redoes chunk 2 (its runs part is missing), replaces the orphan, finishes.
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), rows(&reference, "runs"));
    assert_eq!(rows(&out, "timeseries"), rows(&reference, "timeseries"));
    let st = run(&["status", out.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(0), "{}", text(&st));
}
