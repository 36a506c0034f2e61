//! Issue 18, items 7-10 and the small items: limits that refuse (exit 2, with the reason and the
//! allowed range) instead of taking the machine down; SIGINT/SIGTERM at any moment of `run` and
//! `analyze` exit 130 with a message and leave nothing half-written; planning memory that does
//! not grow with the run count. These run the real binary.

mod common;
use common::*;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// 480 runs in parts of 4: long enough on one thread to be interrupted part-way.
const LONG: &str = "name = \"long\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = { linspace = [0.5, 9.5, 480] }\n[output]\nchunk_runs = 4\n";

/// Wait for `child` at most `secs`, killing it (and failing) past that: a limit that is not
/// enforced must not hang the suite.
fn wait_at_most(mut child: Child, secs: u64, what: &str) -> Output {
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("{what}: still running after {secs} s (not refused): {}", text(&o));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run_at_most(args: &[&str], secs: u64) -> Output {
    let child = bin().args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    wait_at_most(child, secs, &format!("{args:?}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Nothing of a dataset at `out`, or an empty directory.
fn nothing_written(out: &Path) -> bool {
    std::fs::read_dir(out).map(|mut r| r.next().is_none()).unwrap_or(true)
}

#[test]
fn threads_above_the_bound_are_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "a.toml", LONG);
    let out = d.path().join("out");
    let max = hydrosweep::runner::limits::max_threads();
    assert!((64..100_000).contains(&max));
    for cmd in [vec!["run", s(&spec), "--out", s(&out), "--quiet"], vec!["plan", s(&spec)]] {
        let mut args = cmd.clone();
        args.extend(["--threads", "100000"]);
        let o = run_at_most(&args, 20);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let e = stderr(&o);
        assert!(e.contains("--threads") && e.contains("100000") && e.contains(&format!("[1, {max}]")), "{e}");
    }
    assert!(nothing_written(&out));
    // The bound itself is accepted.
    let o = run_at_most(&["plan", s(&spec), "--threads", &max.to_string()], 60);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_shard_count_above_the_run_count_is_refused_and_status_never_allocates_per_shard() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "a.toml", LONG);
    let out = d.path().join("out");
    let o = run_at_most(&["run", s(&spec), "--out", s(&out), "--quiet", "--shard", "1/99999999999"], 20);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // The count echoed exactly (not 1e11), with the allowed range.
    let e = stderr(&o);
    assert!(e.contains("--shard") && e.contains("99999999999") && e.contains("[1, 480]"), "{e}");
    assert!(nothing_written(&out));
    // 480 shards of 480 runs is the largest count allowed.
    let o = run_at_most(&["run", s(&spec), "--out", s(&out), "--quiet", "--shard", "0/480"], 60);
    assert!(o.status.success(), "{}", text(&o));
    // A sealed manifest that claims an absurd shard count (as an older binary could write it):
    // `status` reports it without allocating per shard. (Edited by hand without resealing, it
    // is a broken seal: tests/manifest_seal.rs.)
    let manifest = out.join("hydrosweep.json");
    let mut m: hydrosweep::dataset::Manifest = serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    m.shards = 99_999_999_999;
    std::fs::write(&manifest, serde_json::to_string_pretty(&m.sealed()).unwrap()).unwrap();
    let st = run_at_most(&["status", s(&out)], 20);
    assert_eq!(st.status.code(), Some(3), "missing runs, not an abort: {}", text(&st));
    let t = String::from_utf8_lossy(&st.stdout).to_string();
    assert!(t.contains("0/99999999999") && t.contains("shards 120..99999999998 of 99999999999 have no part planned"), "{t}");
}

#[test]
fn status_of_an_empty_directory_is_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let o = run(&["status", s(d.path())]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("empty"), "{}", text(&o));
}

#[test]
fn chunk_runs_in_base_is_told_it_belongs_in_output() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "a.toml", "name = \"x\"\n[base]\ndirection = \"hoist\"\nchunk_runs = 8\n[[grid]]\nH = [1, 2]\n");
    for cmd in ["plan", "run"] {
        let o = run(&[cmd, s(&spec), "--out", s(&d.path().join("out"))][..if cmd == "plan" { 2 } else { 4 }]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(stderr(&o).contains("base.chunk_runs") && stderr(&o).contains("[output]"), "{}", text(&o));
    }
}

/// The sampling step a message suggests: the number after `sample_dt ≥ ` (or `[`).
fn suggested_dt(msg: &str, after: &str) -> f64 {
    let tail = &msg[msg.find(after).unwrap_or_else(|| panic!("no {after:?} in {msg}")) + after.len()..];
    let num: String = tail.chars().take_while(|c| c.is_ascii_digit() || ".e-+".contains(*c)).collect();
    num.parse().unwrap_or_else(|_| panic!("{num:?} in {msg}"))
}

#[test]
fn a_too_fine_sample_dt_is_refused_with_a_hint_that_is_accepted() {
    let d = tempfile::tempdir().unwrap();
    let body = |dt: f64| format!("name = \"fine\"\n[base]\ndirection = \"hoist\"\nt_end = 15\n[[grid]]\nH = [2, 5, 8, 9]\n[output]\ntimeseries = true\nsample_dt = {dt:e}\n");
    // 1e-7: over the 10^7 samples per run; 1.6e-6: 9.4e6 samples, whose buffer (about 2.4 GB in
    // flight) is over the default memory budget of 2 GiB.
    let mut hints = Vec::new();
    for dt in [1e-7, 1.6e-6] {
        let spec = write_spec(d.path(), "fine.toml", &body(dt));
        let out = d.path().join("out");
        for args in [vec!["plan", s(&spec)], vec!["run", s(&spec), "--out", s(&out), "--quiet"]] {
            let o = run_at_most(&args, 60);
            assert_eq!(o.status.code(), Some(2), "sample_dt {dt}: {}", text(&o));
            let e = stderr(&o);
            assert!(e.contains("output.sample_dt"), "{e}");
            let hint = suggested_dt(&e, "sample_dt ≥ ");
            assert!(hint > dt, "the hint {hint} is not above the refused {dt}");
            hints.push(hint);
        }
        assert!(nothing_written(&out));
    }
    // Each hinted step itself passes the same checks (plan calibrates on the 4 runs with their
    // ~8e6-sample series: tens of seconds on a loaded machine, so each distinct hint once).
    hints.sort_by(f64::total_cmp);
    hints.dedup();
    for hint in hints {
        let ok = write_spec(d.path(), "hint.toml", &body(hint));
        let p = run_at_most(&["plan", s(&ok)], 300);
        assert!(p.status.success(), "the suggested sample_dt {hint} is refused too: {}", text(&p));
    }
    // `case --sample-dt`: the hint is within the limit of 10^7 samples.
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--timeseries", s(&d.path().join("ts.parquet")), "--sample-dt", "1e-7"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let hint = suggested_dt(&stderr(&o), "allowed range [");
    let t_end = hydrosweep::model::Params::default().t_end;
    assert!(t_end / hint + 1.0 <= 1e7 && hint > 1e-7, "{hint}: {}", text(&o));
}

#[test]
fn chunks_shrink_to_the_memory_budget_with_the_same_rows() {
    let d = tempfile::tempdir().unwrap();
    // 100,001 samples per run: 25.6 MB in flight per run by the budget's measure, so 2 runs per
    // part under 64 MiB (32 without the budget's pressure).
    let body = "name = \"budget\"\n[base]\ndirection = \"hoist\"\nt_end = 10\n[[grid]]\nH = [2, 5, 8]\n[output]\ntimeseries = true\nsample_dt = 1e-4\n";
    let spec = write_spec(d.path(), "b.toml", body);
    let (small, free) = (d.path().join("small"), d.path().join("free"));
    let o = run_at_most(&["run", s(&spec), "--out", s(&small), "--quiet", "--memory-budget", "64MiB"], 300);
    assert!(o.status.success(), "{}", text(&o));
    let o = run_at_most(&["run", s(&spec), "--out", s(&free), "--quiet"], 300);
    assert!(o.status.success(), "{}", text(&o));
    let chunk = |dir: &Path| {
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("hydrosweep.json")).unwrap()).unwrap();
        m["chunk_runs"].as_u64().unwrap()
    };
    assert_eq!((chunk(&small), chunk(&free)), (2, 32));
    assert_eq!(parts(&small, "timeseries").len(), 2);
    assert_eq!(rows(&small, "runs"), rows(&free, "runs"));
    assert_eq!(rows(&small, "timeseries"), rows(&free, "timeseries"));
    // An explicit chunk_runs over the budget is refused, naming the most that fits.
    let spec = write_spec(d.path(), "c.toml", &format!("{body}chunk_runs = 3\n"));
    let o = run(&["run", s(&spec), "--out", s(&d.path().join("c")), "--quiet", "--memory-budget", "64MiB"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("output.chunk_runs") && stderr(&o).contains("[1, 2]"), "{}", text(&o));
    // A budget that is not a size.
    let o = run(&["run", s(&spec), "--out", s(&d.path().join("c")), "--memory-budget", "lots"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("--memory-budget"), "{}", text(&o));
}

#[test]
fn a_dataset_larger_than_the_free_space_is_refused_unless_yes() {
    let d = tempfile::tempdir().unwrap();
    // 40,000 runs of 10^6 samples: about 1.4 TB by the plan's estimate (35 bytes a sample).
    let body = "name = \"huge\"\n[base]\ndirection = \"hoist\"\nt_end = 1000\n[[grid]]\nH = { linspace = [0.5, 9.5, 200] }\nk_l = { linspace = [0.5, 2.0, 200] }\n[output]\ntimeseries = true\nsample_dt = 1e-3\n";
    let spec = write_spec(d.path(), "huge.toml", body);
    let out = d.path().join("out");
    let free = hydrosweep::runner::limits::free_bytes(d.path()).expect("statvfs");
    let estimate = hydrosweep::runner::limits::dataset_bytes(40_000, Some(1e6 + 1.0));
    assert!(estimate > free as f64, "this filesystem has {free} bytes free, more than the test's {estimate}");
    let o = run_at_most(&["run", s(&spec), "--out", s(&out), "--quiet"], 60);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains("--out") && e.contains("free") && e.contains("--yes"), "{e}");
    assert!(nothing_written(&out));
}

#[test]
fn a_bootstrap_that_does_not_fit_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "i.toml", ISHIGAMI);
    let ds = d.path().join("ds");
    let o = run_at_most(&["run", s(&spec), "--out", s(&ds), "--quiet"], 120);
    assert!(o.status.success(), "{}", text(&o));
    // A count past the flag's own range is refused with the range (issue 28).
    let o = run_at_most(&["analyze", s(&ds), "--resamples", "1000000000"], 30);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains("--resamples") && e.contains("1000000000") && e.contains("allowed range [0, 1000000]"), "{e}");
    assert!(!ds.join("sensitivity").exists());
    // Inside the range but past the memory budget: refused with the largest count that fits.
    let o = run_at_most(&["analyze", s(&ds), "--resamples", "1000000", "--memory-budget", "64MiB"], 30);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains("--resamples") && e.contains("1000000") && e.contains("allowed: --resamples in [0, "), "{e}");
    assert!(!ds.join("sensitivity").exists());
    // The largest count it names fits the budget it names; a smaller budget lowers it.
    let max = |o: &Output| -> u64 {
        let e = stderr(o);
        let t = &e[e.find("in [0, ").unwrap() + 7..];
        t[..t.find(']').unwrap()].parse().unwrap()
    };
    let small = run(&["analyze", s(&ds), "--resamples", "1000000", "--memory-budget", "2MiB"]);
    assert_eq!(small.status.code(), Some(2), "{}", text(&small));
    assert!(max(&small) * 30 < max(&o) && max(&small) > 1000 && max(&o) < 1_000_000, "{} vs {}", max(&small), max(&o));
}

const ISHIGAMI: &str = "name = \"ishigami\"\nmodel = \"ishigami\"\n[sensitivity]\nmethod = \"sobol\"\nn = 4096\nsecond_order = true\nseed = 7\n[factors]\nx1 = { uniform = [-3.14159, 3.14159] }\nx2 = { uniform = [-3.14159, 3.14159] }\nx3 = { uniform = [-3.14159, 3.14159] }\n";

/// Peak resident memory of a child process, in kB, by polling its /proc high-water mark until
/// it exits (the mark only grows, so the last reading before the exit is the peak).
fn peak_rss_kb(mut child: Child) -> (Output, u64) {
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    while child.try_wait().unwrap().is_none() {
        if let Ok(t) = std::fs::read_to_string(&status) {
            if let Some(l) = t.lines().find(|l| l.starts_with("VmHWM:")) {
                peak = peak.max(l.split_whitespace().nth(1).unwrap().parse().unwrap());
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    (child.wait_with_output().unwrap(), peak)
}

#[test]
fn planning_memory_does_not_grow_with_the_run_count() {
    let d = tempfile::tempdir().unwrap();
    // 2e7 grid points: 160 MB if the planner kept 8 bytes a run.
    let body = "name = \"big\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = { linspace = [0.5, 9.5, 5000] }\nk_l = { linspace = [0.5, 2.0, 4000] }\n";
    let spec = write_spec(d.path(), "big.toml", body);
    let child = bin().args(["plan", s(&spec), "--threads", "2"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let (o, kb) = peak_rss_kb(child);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("20,000,000 valid"), "{}", text(&o));
    assert!(kb > 0 && kb < 80_000, "plan of 2e7 runs peaked at {kb} kB");
}

/// Spawn with SIGINT and SIGTERM blocked: a signal sent before the child has installed its
/// handler waits (the mask is inherited across exec) until the handler is in place, so "at 0 ms"
/// is deterministic. The child must unblock them itself.
fn spawn_masked(args: &[&str]) -> Child {
    let mut cmd = bin();
    cmd.args(args).stdout(Stdio::piped()).stderr(Stdio::piped());
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let mut set: libc::sigset_t = std::mem::zeroed();
            libc::sigemptyset(&mut set);
            libc::sigaddset(&mut set, libc::SIGINT);
            libc::sigaddset(&mut set, libc::SIGTERM);
            libc::sigprocmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
            Ok(())
        });
    }
    cmd.spawn().unwrap()
}

/// Every part under DIR/runs and DIR/timeseries is complete (it reads), and no temporary file of
/// the process is left.
fn assert_nothing_half_written(out: &Path) {
    for sub in ["runs", "timeseries"] {
        for p in parts(out, sub) {
            let _ = rows_of_file(&p); // panics on a truncated or half-written file
        }
    }
    let tmp: Vec<_> = std::fs::read_dir(out.join(".tmp")).map(|r| r.flatten().map(|e| e.path()).collect()).unwrap_or_default();
    assert!(tmp.is_empty(), "left behind: {tmp:?}");
}

fn sigterm_after(child: &Child, ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
}

#[test]
fn sigterm_at_any_moment_of_run_exits_130_and_resumes_to_the_clean_dataset() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "long.toml", LONG);
    let reference = d.path().join("ref");
    assert!(run(&["run", s(&spec), "--out", s(&reference), "--quiet", "--threads", "1"]).status.success());
    for (i, ms) in [0u64, 5, 20, 50, 150].into_iter().enumerate() {
        let out = d.path().join(format!("out{i}"));
        let child = spawn_masked(&["run", s(&spec), "--out", s(&out), "--threads", "1"]);
        sigterm_after(&child, ms);
        let o = wait_at_most(child, 120, "run after SIGTERM");
        assert_eq!(o.status.code(), Some(130), "SIGTERM at {ms} ms: {}", text(&o));
        assert!(stderr(&o).contains("interrupted:") && stderr(&o).contains("--resume"), "SIGTERM at {ms} ms: {}", text(&o));
        assert_nothing_half_written(&out);
        assert!(parts(&out, "runs").len() < 120, "SIGTERM at {ms} ms did not stop the run");
        let o = run(&["run", s(&spec), "--out", s(&out), "--quiet", "--resume"]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(rows(&out, "runs"), rows(&reference, "runs"), "SIGTERM at {ms} ms");
    }
    // During validation of a large grid (2e6 points): nothing is written at all.
    let big = write_spec(d.path(), "big.toml", "name = \"big\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = { linspace = [0.5, 9.5, 2000] }\nk_l = { linspace = [0.5, 2.0, 1000] }\n");
    let out = d.path().join("big");
    let child = spawn_masked(&["run", s(&big), "--out", s(&out), "--threads", "2"]);
    sigterm_after(&child, 100);
    let o = wait_at_most(child, 120, "run after SIGTERM in validation");
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert!(stderr(&o).contains("interrupted:"), "{}", text(&o));
    assert!(nothing_written(&out), "written during validation");
}

const GRID: &str = "name = \"extend\"\n[base]\nt_end = 8.0\n[[grid]]\ndirection = [\"hoist\", \"lower\"]\nH = [2.0, 5.0, 8.0]\nk_l = [1.0]\n[output]\nchunk_runs = 2\ntimeseries = true\nsample_dt = 0.01\n";

#[test]
fn sigterm_at_the_start_of_an_extension_then_resume_gives_the_fresh_dataset() {
    let d = tempfile::tempdir().unwrap();
    let a = write_spec(d.path(), "a.toml", GRID);
    let b = write_spec(d.path(), "b.toml", &GRID.replace("[2.0, 5.0, 8.0]", "[2.0, 3.5, 5.0, 8.0]"));
    let fresh = d.path().join("fresh");
    assert!(run(&["run", s(&b), "--out", s(&fresh), "--quiet"]).status.success());
    for ms in [0u64, 10] {
        let out = d.path().join(format!("out{ms}"));
        assert!(run(&["run", s(&a), "--out", s(&out), "--quiet"]).status.success());
        let child = spawn_masked(&["run", s(&b), "--out", s(&out), "--resume"]);
        sigterm_after(&child, ms);
        let o = wait_at_most(child, 120, "extension after SIGTERM");
        // 130, or (a signal after the last part) still 130: never a silent death.
        assert_eq!(o.status.code(), Some(130), "SIGTERM at {ms} ms: {}", text(&o));
        assert!(stderr(&o).contains("interrupted:"), "{}", text(&o));
        assert_nothing_half_written(&out);
        let o = run(&["run", s(&b), "--out", s(&out), "--quiet", "--resume"]);
        assert!(o.status.success(), "{}", text(&o));
        assert_eq!(rows(&out, "runs"), rows(&fresh, "runs"));
        assert_eq!(rows(&out, "timeseries"), rows(&fresh, "timeseries"));
    }
}

#[test]
fn the_progress_count_of_an_extension_ends_at_its_total() {
    let d = tempfile::tempdir().unwrap();
    let a = write_spec(d.path(), "a.toml", GRID);
    let b = write_spec(d.path(), "b.toml", &GRID.replace("[2.0, 5.0, 8.0]", "[2.0, 3.5, 5.0, 8.0]"));
    let out = d.path().join("out");
    assert!(run(&["run", s(&a), "--out", s(&out), "--quiet"]).status.success());
    // Not a TTY: plain progress lines on stderr.
    let o = run(&["run", s(&b), "--out", s(&out), "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    let counts: Vec<(u64, u64)> = stderr(&o)
        .lines()
        .filter_map(|l| l.strip_prefix("progress: "))
        .map(|l| {
            let (a, b) = l.split_whitespace().next().unwrap().split_once('/').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    assert!(!counts.is_empty(), "no progress line: {}", text(&o));
    assert!(counts.iter().all(|(a, b)| a <= b), "{counts:?}");
    // 8 runs written: 2 computed, 6 carried over from the earlier plan.
    assert_eq!(counts.last(), Some(&(8, 8)), "{}", text(&o));
}

#[test]
fn sigterm_during_analyze_exits_130_and_writes_nothing() {
    let d = tempfile::tempdir().unwrap();
    // One scramble (replicates = 1): the intervals are a bootstrap of 20,000 resamples, seconds
    // of work, so each signal arrives while analyze runs (with the default 8 replicates it is
    // done in a few ms and there is nothing to interrupt).
    let spec = write_spec(d.path(), "i.toml", &ISHIGAMI.replace("seed = 7\n", "seed = 7\nreplicates = 1\n"));
    let ds = d.path().join("ds");
    assert!(run(&["run", s(&spec), "--out", s(&ds), "--quiet"]).status.success());
    for ms in [0u64, 30, 200, 1000] {
        let child = spawn_masked(&["analyze", s(&ds), "--resamples", "20000"]);
        sigterm_after(&child, ms);
        let o = wait_at_most(child, 300, "analyze after SIGTERM");
        assert_eq!(o.status.code(), Some(130), "SIGTERM at {ms} ms: {}", text(&o));
        assert!(stderr(&o).contains("interrupted:"), "{}", text(&o));
        let files: Vec<_> = std::fs::read_dir(ds.join("sensitivity")).map(|r| r.flatten().map(|e| e.path()).collect()).unwrap_or_default();
        assert!(files.is_empty(), "SIGTERM at {ms} ms: written {files:?}");
    }
}

#[test]
fn the_resume_hint_is_a_command_a_shell_runs_as_printed() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("it's a \"dir\" $HOME");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = write_spec(&dir, "long spec.toml", LONG);
    let out = dir.join("out put");
    let child = spawn_masked(&["run", s(&spec), "--out", s(&out), "--threads", "1"]);
    sigterm_after(&child, 0);
    let o = wait_at_most(child, 120, "run after SIGTERM");
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    let e = stderr(&o);
    let start = e.find("resume with `").unwrap() + "resume with `".len();
    let cmd = &e[start..start + e[start..].find('`').unwrap()];
    let cmd = cmd.replacen("hydrosweep", &hydrosweep_quoted(), 1);
    let o = std::process::Command::new("sh").arg("-c").arg(format!("{cmd} --quiet")).output().unwrap();
    assert!(o.status.success(), "{cmd}: {}", text(&o));
    assert_eq!(parts(&out, "runs").len(), 120);
}

fn hydrosweep_quoted() -> String {
    hydrosweep::runner::interrupt::shell_quote(env!("CARGO_BIN_EXE_hydrosweep"))
}

/// The fault-injection hook (HYDROSWEEP_FAULT) is only in builds made with the cargo feature
/// `fault-injection`: a binary built without it does not even contain the variable's name.
#[test]
fn the_fault_hook_is_only_in_fault_injection_builds() {
    let exe = std::fs::read(env!("CARGO_BIN_EXE_hydrosweep")).unwrap();
    let has = exe.windows(b"HYDROSWEEP_FAULT".len()).any(|w| w == b"HYDROSWEEP_FAULT");
    assert_eq!(has, cfg!(feature = "fault-injection"), "hook present: {has}");
}

/// The runner lists a chunk's run ids by rank (no list of the plan's ids): with `skip_invalid`
/// dropping points across several of the planner's 65,536-point index chunks, every rank maps to
/// the id the plain scan gives, and chunks of any size concatenate to the scan.
#[test]
fn run_ids_by_rank_equal_the_scan_with_invalid_points() {
    use hydrosweep::study::{Plan, Spec};
    // 300 x 300 (bore, rod) points, rod >= bore invalid (about half), 90,000 points in 2 chunks;
    // then a second block, all valid.
    let text = "name = \"skip\"\nskip_invalid = true\n[base]\ndirection = \"hoist\"\nH = 5\n\
                [[grid]]\nbore = { linspace = [0.2, 0.5, 300] }\nrod = { linspace = [0.1, 0.45, 300] }\n\
                [[grid]]\nk_l = [1, 2, 3]\n";
    let mut spec = Spec::parse(text, "skip.toml").unwrap();
    spec.allow_implausible = true;
    let p = Plan::new(spec, false).unwrap();
    assert!(p.n_invalid() > 10_000 && p.len() > 10_000, "{} invalid of {}", p.n_invalid(), p.total());
    let scan: Vec<u64> = p.run_ids().collect();
    assert_eq!(scan.len() as u64, p.len());
    for (rank, &id) in scan.iter().enumerate() {
        assert_eq!(p.nth_run(rank as u64), id, "rank {rank}");
    }
    for chunk in [1u64, 7, 4096, 65_536, 100_000] {
        let mut all = Vec::new();
        let mut first = 0;
        while first < p.len() {
            let ids = p.runs_from(first, chunk);
            assert_eq!(ids.len() as u64, chunk.min(p.len() - first));
            all.extend(ids);
            first += chunk;
        }
        assert_eq!(all, scan, "chunks of {chunk}");
    }
}
