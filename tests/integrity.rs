//! A dataset you can trust (issue 18, items 1-6), attacked through the binary: concurrent
//! writers, duplicate shards, flipped bytes, truncated / zero-length / foreign / stray / deleted
//! parts, time-series parts, a missing manifest, another host's temporary directory. After every
//! attack the dataset is either refused with a clear message or byte for byte the dataset of a
//! clean run of its spec (parts are deterministic: same spec, same bytes).
//!
//! `HYDROSWEEP_TEST_BIN=/path/to/hydrosweep` runs these against another binary (e.g. the one
//! before issue 18, where each of them fails).

mod common;
use common::{parts, text, write_spec, GRID_240, GRID_9600, GRID_TS_12};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

fn hs() -> Command {
    Command::new(std::env::var("HYDROSWEEP_TEST_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_hydrosweep").to_string()))
}

fn go(args: &[&str]) -> Output {
    hs().args(args).output().expect("binary runs")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// 240 runs in 12 parts of 20 (tests/common).
const SPEC: &str = GRID_240;

/// 9,600 runs in 96 parts of 100: a writer that runs for seconds on one thread (tests/common).
const LONG: &str = GRID_9600;

/// 12 runs with time series, 6 parts of 2 (tests/common).
const TS: &str = GRID_TS_12;

/// A Sobol' study of the cylinder: 64 x (4 + 2) = 384 runs in 4 parts of 96.
const SOBOL: &str = concat!(sobol_cylinder_64!("integrity-sobol"), "[output]\nchunk_runs = 96\n");

/// A clean run of `spec` into `dir/name`.
fn clean(dir: &Path, spec: &Path, name: &str) -> PathBuf {
    let out = dir.join(name);
    let o = go(&["run", s(spec), "--out", s(&out), "--quiet", "--threads", "2"]);
    assert!(o.status.success(), "clean run: {}", text(&o));
    out
}

/// The files of `dir/sub` (names and bytes).
fn files(dir: &Path, sub: &str) -> Vec<(String, Vec<u8>)> {
    parts(dir, sub).into_iter().map(|p| (p.file_name().unwrap().to_string_lossy().to_string(), std::fs::read(&p).unwrap())).collect()
}

/// `got` holds exactly the parts of `want`, byte for byte, in runs/ and timeseries/.
fn assert_same_dataset(got: &Path, want: &Path, what: &str) {
    for sub in ["runs", "timeseries"] {
        let (g, w) = (files(got, sub), files(want, sub));
        let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&g), names(&w), "{what}: the part files of {sub}/ differ");
        for ((n, a), (_, b)) in g.iter().zip(&w) {
            assert!(a == b, "{what}: {sub}/{n} differs from the clean run's");
        }
    }
}

fn status(dir: &Path, verify: bool) -> Output {
    let mut a = vec!["status", s(dir)];
    if verify {
        a.push("--verify");
    }
    go(&a)
}

fn part(k: usize) -> String {
    format!("part-{k:09}.parquet")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Wait until `child` has written its manifest (and so holds the dataset), asserting that it is
/// still running.
fn wait_started(child: &mut Child, out: &Path) {
    let t0 = Instant::now();
    while !out.join("hydrosweep.json").exists() || parts(out, "runs").is_empty() {
        assert!(child.try_wait().unwrap().is_none(), "the writer ended before it was attacked");
        assert!(t0.elapsed() < Duration::from_secs(120), "the writer wrote nothing in 120 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The fault-injection environment that holds a writer after its first part until `gate`
/// exists (`open`): attacks then meet a writer that is provably running, on any machine.
fn held(gate: &Path) -> (&'static str, String) {
    ("HYDROSWEEP_FAULT", format!("hold_until:{}", gate.display()))
}

fn open(gate: &Path) {
    std::fs::write(gate, b"").unwrap();
}

fn still_running(child: &mut Child, what: &str) {
    assert!(child.try_wait().unwrap().is_none(), "the first writer finished before {what}: make LONG longer");
}

/// A refusal names the holder: its host, pid and since when.
fn names_holder(o: &Output) -> bool {
    let e = stderr(o);
    e.contains("pid ") && e.contains("host ") && e.contains("since ")
}

#[test]
fn two_writers_of_different_specs_started_at_once_one_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let a = write_spec(d.path(), "a.toml", LONG);
    let b = write_spec(d.path(), "b.toml", &LONG.replace("t_end = 8.0", "t_end = 9.0"));
    let out = d.path().join("out");
    for trial in 0..3 {
        let _ = std::fs::remove_dir_all(&out);
        let gate = d.path().join(format!("gate-{trial}"));
        let (k, v) = held(&gate);
        let start = |spec: &Path| hs().args(["run", s(spec), "--out", s(&out), "--quiet", "--threads", "1"]).env(k, &v).stderr(std::process::Stdio::piped()).spawn().unwrap();
        let (mut ca, mut cb) = (start(&a), start(&b));
        // The winner is held after its first part; the loser is refused meanwhile. Then the
        // winner goes on.
        let t0 = Instant::now();
        while ca.try_wait().unwrap().is_none() && cb.try_wait().unwrap().is_none() {
            assert!(t0.elapsed() < Duration::from_secs(120), "trial {trial}: neither writer ended in 120 s");
            std::thread::sleep(Duration::from_millis(5));
        }
        open(&gate);
        let (oa, ob) = (ca.wait_with_output().unwrap(), cb.wait_with_output().unwrap());
        let (ka, kb) = (oa.status.code(), ob.status.code());
        // Exactly one wins; the other is refused at once, naming the holder.
        let (winner, loser) = match (ka, kb) {
            (Some(0), Some(2)) => (&a, &ob),
            (Some(2), Some(0)) => (&b, &oa),
            _ => panic!("trial {trial}: exit codes {ka:?} and {kb:?}\nA: {}\nB: {}", text(&oa), text(&ob)),
        };
        assert!(names_holder(loser) && stderr(loser).contains("being written by another hydrosweep"), "trial {trial}: {}", text(loser));
        // Every trial: the winner's dataset is that of a clean run of its spec.
        let name = if winner == &a { "ref-a" } else { "ref-b" };
        let want = if d.path().join(name).exists() { d.path().join(name) } else { clean(d.path(), winner, name) };
        assert_same_dataset(&out, &want, &format!("trial {trial}: the winner's dataset"));
        assert_eq!(status(&out, true).status.code(), Some(0), "{}", text(&status(&out, true)));
    }
}

#[test]
fn force_resume_and_a_foreign_shard_while_a_writer_runs_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let a = write_spec(d.path(), "a.toml", LONG);
    let b = write_spec(d.path(), "b.toml", &LONG.replace("t_end = 8.0", "t_end = 15.0"));
    // A larger grid that contains every run of `a`: an extension with --resume.
    let c = write_spec(d.path(), "c.toml", &LONG.replace("k_l = [0.5, 1.5]", "k_l = [0.5, 1.5, 2.5]"));
    let out = d.path().join("out");
    let gate = d.path().join("gate");
    let (k, v) = held(&gate);
    let mut writer = hs().args(["run", s(&a), "--out", s(&out), "--quiet", "--threads", "1"]).env(k, &v).spawn().unwrap();
    wait_started(&mut writer, &out);
    // --force of another spec, --resume of the same spec, a shard of another split: each exit 2
    // at once naming the holder, and nothing of the running writer's dataset changes.
    let attacks: [Vec<&str>; 5] = [
        vec!["run", s(&c), "--out", s(&out), "--quiet", "--resume"],
        vec!["run", s(&b), "--out", s(&out), "--quiet", "--force"],
        vec!["run", s(&a), "--out", s(&out), "--quiet", "--resume"],
        vec!["run", s(&a), "--out", s(&out), "--quiet", "--resume", "--shard", "999/1000"],
        vec!["run", s(&b), "--out", s(&out), "--quiet", "--resume", "--force", "--shard", "1/2"],
    ];
    for args in &attacks {
        let o = go(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(names_holder(&o), "{args:?}: {}", text(&o));
        still_running(&mut writer, "the attacks");
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("hydrosweep.json")).unwrap()).unwrap();
        assert_eq!(m["shards"], 1, "{args:?} rewrote the manifest under the running writer");
        assert!(m["spec_toml"].as_str().unwrap().contains("t_end = 8.0"), "{args:?} rewrote the manifest");
    }
    open(&gate);
    assert!(writer.wait().unwrap().success());
    let want = clean(d.path(), &a, "ref");
    assert_same_dataset(&out, &want, "after the attacks");
    assert_eq!(status(&out, true).status.code(), Some(0));
}

#[test]
fn a_duplicate_shard_is_refused_and_the_other_shard_joins() {
    let d = tempfile::tempdir().unwrap();
    let a = write_spec(d.path(), "a.toml", LONG);
    let out = d.path().join("out");
    let shard = |i: &str| hs().args(["run", s(&a), "--out", s(&out), "--quiet", "--threads", "1", "--shard", i]).spawn().unwrap();
    let gate = d.path().join("gate");
    let (k, v) = held(&gate);
    let mut first = hs().args(["run", s(&a), "--out", s(&out), "--quiet", "--threads", "1", "--shard", "0/2"]).env(k, &v).spawn().unwrap();
    wait_started(&mut first, &out);
    let o = go(&["run", s(&a), "--out", s(&out), "--quiet", "--threads", "1", "--shard", "0/2"]);
    assert_eq!(o.status.code(), Some(2), "the duplicate shard: {}", text(&o));
    assert!(stderr(&o).contains("shard 0/2") && names_holder(&o), "{}", text(&o));
    still_running(&mut first, "the duplicate shard");
    // The whole plan without --shard is another writer too.
    let o = go(&["run", s(&a), "--out", s(&out), "--quiet", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    still_running(&mut first, "the unsharded resume");
    // A shard of another split of the same spec would rewrite the manifest's shard count under
    // the running shard: refused, with or without --resume, and the manifest is unchanged.
    for extra in [&[][..], &["--resume"][..]] {
        let mut args = vec!["run", s(&a), "--out", s(&out), "--quiet", "--threads", "1", "--shard", "2/3"];
        args.extend_from_slice(extra);
        let o = go(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(stderr(&o).contains("2-way split") && names_holder(&o), "{args:?}: {}", text(&o));
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("hydrosweep.json")).unwrap()).unwrap();
        assert_eq!(m["shards"], 2, "{args:?} rewrote the shard count under the running shard");
        still_running(&mut first, "the other split's shard");
    }
    // The other shard of another spec, with or without --force, may not join nor discard.
    let b = write_spec(d.path(), "b.toml", &LONG.replace("t_end = 8.0", "t_end = 9.0"));
    for force in [false, true] {
        let mut args = vec!["run", s(&b), "--out", s(&out), "--quiet", "--shard", "1/2"];
        if force {
            args.push("--force");
        }
        let o = go(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(!force || names_holder(&o), "{args:?}: {}", text(&o));
        still_running(&mut first, "the other spec's shard");
    }
    // The other shard of the split writes side by side.
    let mut second = shard("1/2");
    assert!(second.wait().unwrap().success());
    open(&gate);
    assert!(first.wait().unwrap().success());
    let want = clean(d.path(), &a, "ref");
    assert_same_dataset(&out, &want, "two shards");
    assert_eq!(status(&out, true).status.code(), Some(0));
}

fn flip_middle_byte(p: &Path) {
    let mut b = std::fs::read(p).unwrap();
    let i = b.len() / 2;
    b[i] ^= 0x10;
    std::fs::write(p, b).unwrap();
}

#[test]
fn a_flipped_byte_in_a_sobol_runs_part_is_refused_then_repaired() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "sobol.toml", SOBOL);
    let want = clean(d.path(), &spec, "ref");
    let out = clean(d.path(), &spec, "out");
    assert_eq!(parts(&out, "runs").len(), 4);
    let analyze = |dir: &Path| go(&["analyze", s(dir), "--json", "--resamples", "50"]);
    let reference = analyze(&want);
    assert!(reference.status.success(), "{}", text(&reference));
    let victim = out.join("runs").join(part(2));
    flip_middle_byte(&victim);
    // status --verify: exit 1 naming the part.
    let o = status(&out, true);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains(&part(2)) && text(&o).contains("sha256"), "{}", text(&o));
    // analyze refuses it, naming it; with the first part zero-length too, naming both.
    let o = analyze(&out);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(stderr(&o).contains(&part(2)) && stderr(&o).contains("sha256"), "{}", text(&o));
    std::fs::write(out.join("runs").join(part(0)), b"").unwrap();
    let o = analyze(&out);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(stderr(&o).contains(&part(0)) && stderr(&o).contains(&part(2)) && stderr(&o).contains("2 damaged"), "{}", text(&o));
    // --resume moves it aside, recomputes it and says so.
    let o = go(&["run", s(&spec), "--out", s(&out), "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(stderr(&o).contains("moved aside") && stderr(&o).contains(&format!("runs/{}", part(2))) && stderr(&o).contains(&format!("runs/{}", part(0))), "{}", text(&o));
    assert!(out.join(".damaged").join("runs").join(part(2)).exists());
    assert_same_dataset(&out, &want, "after the repair");
    assert_eq!(status(&out, true).status.code(), Some(0));
    let o = analyze(&out);
    assert!(o.status.success(), "{}", text(&o));
    let (got, want_json) = (String::from_utf8_lossy(&o.stdout).replace(s(&out), "DIR"), String::from_utf8_lossy(&reference.stdout).replace(s(&want), "DIR"));
    assert_eq!(got, want_json, "the indices after the repair differ from the clean dataset's");
}

/// A part of the same design at a larger n (its record vouches for it: same design, its own
/// bytes) copied in beyond the plan, and the short last part of the same design at a smaller n
/// over a full chunk (72 of its 120 runs): `analyze` refuses both, naming them, and `--resume`
/// gives back the clean dataset.
#[test]
fn parts_of_the_same_design_at_another_n_copied_in_are_refused_by_analyze() {
    let d = tempfile::tempdir().unwrap();
    // Parts of 120 runs (20 samples): n = 64 is 384 runs in 4 parts, n = 128 768 in 7, n = 32
    // 192 in 2 (the last of 72).
    let sobol = SOBOL.replace("chunk_runs = 96", "chunk_runs = 120");
    let spec = write_spec(d.path(), "sobol.toml", &sobol);
    let big = write_spec(d.path(), "big.toml", &sobol.replace("n = 64", "n = 128"));
    let small = write_spec(d.path(), "small.toml", &sobol.replace("n = 64", "n = 32"));
    let want = clean(d.path(), &spec, "ref");
    let larger = clean(d.path(), &big, "larger");
    let smaller = clean(d.path(), &small, "smaller");
    let out = clean(d.path(), &spec, "out");
    assert_eq!((parts(&out, "runs").len(), parts(&larger, "runs").len(), parts(&smaller, "runs").len()), (4, 7, 2));
    let rec = |dir: &Path, k: usize| dir.join(".index").join("runs").join(format!("{}.json", part(k)));
    std::fs::copy(larger.join("runs").join(part(5)), out.join("runs").join(part(5))).unwrap();
    std::fs::copy(rec(&larger, 5), rec(&out, 5)).unwrap();
    // n = 32's short last part holds the first 72 runs of chunk 1 of n = 64.
    std::fs::copy(smaller.join("runs").join(part(1)), out.join("runs").join(part(1))).unwrap();
    std::fs::copy(rec(&smaller, 1), rec(&out, 1)).unwrap();
    let analyze = |dir: &Path| go(&["analyze", s(dir), "--json", "--resamples", "50"]);
    let reference = analyze(&want);
    assert!(reference.status.success(), "{}", text(&reference));
    let o = analyze(&out);
    assert_eq!(o.status.code(), Some(1), "analyze read parts of another n: {}", text(&o));
    let e = stderr(&o);
    assert!(e.contains(&part(5)) && e.contains("not a part of this plan") && e.contains(&part(1)) && e.contains("72 rows") && e.contains("2 damaged"), "{e}");
    let o = status(&out, false);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains(&part(5)) && text(&o).contains(&part(1)), "{}", text(&o));
    let o = go(&["run", s(&spec), "--out", s(&out), "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(stderr(&o).contains(&format!("runs/{}", part(5))) && stderr(&o).contains(&format!("runs/{}", part(1))), "{}", text(&o));
    assert_same_dataset(&out, &want, "after the repair");
    let o = analyze(&out);
    assert!(o.status.success(), "{}", text(&o));
    let (got, want_json) = (String::from_utf8_lossy(&o.stdout).replace(s(&out), "DIR"), String::from_utf8_lossy(&reference.stdout).replace(s(&want), "DIR"));
    assert_eq!(got, want_json, "the indices after the repair differ from the clean dataset's");
}

#[test]
fn truncated_zero_length_foreign_stray_and_deleted_parts_are_found_and_repaired() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let other = write_spec(d.path(), "o.toml", &SPEC.replace("t_end = 8.0", "t_end = 9.0"));
    let want = clean(d.path(), &spec, "ref");
    let foreign = clean(d.path(), &other, "other");
    let rechunked = clean(d.path(), &write_spec(d.path(), "c10.toml", &SPEC.replace("chunk_runs = 20", "chunk_runs = 10")), "c10");
    let out = clean(d.path(), &spec, "out");
    let runs = out.join("runs");
    // Truncated, zero length, from another spec (the part alone; and with its record), stray
    // copies beside the plan (beyond it, and under a name that parses to a planned index),
    // deleted.
    let p1 = runs.join(part(1));
    let b = std::fs::read(&p1).unwrap();
    std::fs::write(&p1, &b[..b.len() / 3]).unwrap();
    std::fs::write(runs.join(part(2)), b"").unwrap();
    std::fs::copy(foreign.join("runs").join(part(3)), runs.join(part(3))).unwrap();
    std::fs::copy(foreign.join("runs").join(part(5)), runs.join(part(5))).unwrap();
    let rec = |dir: &Path, k: usize| dir.join(".index").join("runs").join(format!("{}.json", part(k)));
    if rec(&foreign, 5).exists() {
        std::fs::copy(rec(&foreign, 5), rec(&out, 5)).unwrap();
    }
    std::fs::copy(runs.join(part(0)), runs.join(part(99))).unwrap();
    std::fs::copy(runs.join(part(6)), runs.join("part-6.parquet")).unwrap();
    std::fs::remove_file(runs.join(part(4))).unwrap();
    // Wrong-sized: part 7 of the same grid cut into parts of 10, with its record.
    std::fs::copy(rechunked.join("runs").join(part(7)), runs.join(part(7))).unwrap();
    std::fs::copy(rec(&rechunked, 7), rec(&out, 7)).unwrap();
    // status (without --verify: size, record, plan, strays) names each damaged one, exit 1.
    for verify in [false, true] {
        let o = status(&out, verify);
        assert_eq!(o.status.code(), Some(1), "verify {verify}: {}", text(&o));
        let t = text(&o);
        for name in [part(1), part(2), part(3), part(5), part(7), part(99), "part-6.parquet".to_string()] {
            assert!(t.contains(&name), "verify {verify}: {name} is not named: {t}");
        }
        assert!(t.contains("another spec"), "{t}");
    }
    // --resume moves each aside and recomputes what the plan needs.
    let o = go(&["run", s(&spec), "--out", s(&out), "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    let e = stderr(&o);
    // Chunks 1-5 and 7 are recomputed (120 runs); the strays are only moved.
    assert!(e.contains("moved aside") && e.contains("runs: 120 done (120 already present"), "{e}");
    for name in [part(1), part(2), part(3), part(5), part(7), part(99), "part-6.parquet".to_string()] {
        assert!(e.contains(&format!("runs/{name}")), "{name} not reported: {e}");
    }
    assert_same_dataset(&out, &want, "after the repair");
    assert_eq!(status(&out, true).status.code(), Some(0), "{}", text(&status(&out, true)));
}

#[test]
fn deleted_and_truncated_time_series_parts_are_found_and_recomputed() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "ts.toml", TS);
    let want = clean(d.path(), &spec, "ref");
    let out = clean(d.path(), &spec, "out");
    let ts = out.join("timeseries");
    std::fs::remove_file(ts.join(part(1))).unwrap();
    let p = ts.join(part(4));
    let b = std::fs::read(&p).unwrap();
    std::fs::write(&p, &b[..b.len() - 100]).unwrap();
    // One flipped byte in the samples of chunk 2 (same size: only the sha256 finds it), and a
    // stray copy beside the plan.
    flip_middle_byte(&ts.join(part(2)));
    std::fs::copy(ts.join(part(3)), ts.join(part(6))).unwrap();
    let summary = |o: &Output| String::from_utf8_lossy(&o.stdout).lines().find(|l| l.trim_start().starts_with("all ")).map(|l| l.split_whitespace().map(str::to_string).collect::<Vec<_>>()).unwrap_or_default();
    let o = status(&out, false);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    for name in [part(1), part(4), part(6)] {
        assert!(text(&o).contains(&format!("timeseries/{name}")), "{name}: {}", text(&o));
    }
    // Both chunks count as missing until they are recomputed.
    assert_eq!(summary(&o), ["all", "12", "8", "0", "4"], "{}", text(&o));
    // --verify hashes every byte: the flipped chunk is damaged too.
    let o = status(&out, true);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains(&format!("timeseries/{}", part(2))) && text(&o).contains("sha256"), "{}", text(&o));
    assert_eq!(summary(&o), ["all", "12", "6", "0", "6"], "{}", text(&o));
    let o = go(&["run", s(&spec), "--out", s(&out), "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    let e = stderr(&o);
    assert!(e.contains("runs: 6 done (6 already present"), "{e}");
    for name in [part(2), part(4), part(6)] {
        assert!(e.contains(&format!("timeseries/{name}")), "{name} not reported: {e}");
    }
    assert!(out.join(".damaged").join("timeseries").join(part(2)).exists());
    assert_same_dataset(&out, &want, "after the repair");
    assert_eq!(status(&out, true).status.code(), Some(0));
}

#[test]
fn a_directory_with_parts_and_no_manifest_is_never_adopted() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let other = write_spec(d.path(), "o.toml", &SPEC.replace("t_end = 8.0", "t_end = 9.0"));
    let out = clean(d.path(), &spec, "out");
    std::fs::remove_file(out.join("hydrosweep.json")).unwrap();
    let before = files(&out, "runs");
    for extra in [&[][..], &["--resume"][..]] {
        let mut a = vec!["run", s(&other), "--out", s(&out), "--quiet"];
        a.extend_from_slice(extra);
        let o = go(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {}", text(&o));
        assert!(stderr(&o).contains("no hydrosweep.json") && stderr(&o).contains("--force"), "{}", text(&o));
        assert_eq!(files(&out, "runs"), before, "{a:?} touched the parts");
        assert!(!out.join("hydrosweep.json").exists(), "{a:?} wrote a manifest");
    }
    // --force discards them and writes the other spec's dataset.
    let o = go(&["run", s(&other), "--out", s(&out), "--quiet", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    let want = clean(d.path(), &other, "ref");
    assert_same_dataset(&out, &want, "after --force");
}

#[test]
fn temporary_directories_are_removed_only_when_their_owner_is_provably_dead_here() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let other = write_spec(d.path(), "o.toml", &SPEC.replace("t_end = 8.0", "t_end = 9.0"));
    let out = clean(d.path(), &spec, "out");
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap().trim().replace(['/', ' '], "_");
    let tmp = out.join(".tmp");
    // pid 2^22 + 1 does not exist on any Linux host (above pid_max's limit).
    let make = |name: &str, owner_host: &str| {
        let p = tmp.join(name);
        std::fs::create_dir_all(&p).unwrap();
        std::fs::write(p.join("owner"), format!("host={owner_host} pid=4194305\n")).unwrap();
        std::fs::write(p.join("runs-part-000000003.parquet"), b"being written").unwrap();
        p
    };
    // Another host's writer, whose directory name looks like this host's (same name prefix, a
    // pid that is not alive here): its owner file says whose it is.
    let theirs = make(&format!("{host}-4194305-aaaaaa"), "some-other-host");
    let theirs2 = make("some-other-host-4194305-bbbbbb", "some-other-host");
    // A dead process of this host.
    let dead = make(&format!("{host}-4194305-cccccc"), &host);
    // A process of this host whose pid is not alive here but that still holds its lock (a pid
    // namespace): the lock says it lives.
    let locked = make(&format!("{host}-4194305-dddddd"), &host);
    let f = std::fs::OpenOptions::new().read(true).write(true).open(locked.join("owner")).unwrap();
    use std::os::unix::io::AsRawFd;
    assert_eq!(unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) }, 0);
    let o = go(&["run", s(&spec), "--out", s(&out), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!dead.exists(), "the dead process's directory was kept");
    for p in [&theirs, &theirs2, &locked] {
        assert!(p.join("runs-part-000000003.parquet").exists(), "{} was removed", p.display());
    }
    // --force of another spec discards the dataset, never another host's live directory.
    let o = go(&["run", s(&other), "--out", s(&out), "--quiet", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    for p in [&theirs, &theirs2, &locked] {
        assert!(p.join("runs-part-000000003.parquet").exists(), "--force removed {}", p.display());
    }
    drop(f);
}
