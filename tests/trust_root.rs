//! The manifest is the root of trust, and nothing follows a symlink out of DIR (issue 28): each
//! attack of the issue as written, through the binary, then the dataset or the victim file
//! compared byte for byte.
//!
//! 1. an edited manifest (a criterion's limit, a flipped byte of the stored spec, a value of
//!    the plan, `spec_sha256`, and an edit that reseals everything but the plan) is refused by
//!    every reader (exit 1), and `--resume` with the true spec does not rewrite it;
//! 2. no fixed-name temporary file: links planted at the old names are never written through;
//! 3. a symlinked `DIR/.tmp` (or `runs/`) is refused, and a temporary directory without an
//!    owner file proving a dead owner is never deleted;
//! 4. `--force` moves what is not hydrosweep's to `DIR/.damaged/` and says so;
//! 5. count flags have upper bounds, `--memory-budget` takes `EiB`, a complete dataset signalled
//!    is complete (exit 0), and a signal during the PCE fits is exit 130 with nothing written.
//!
//! `HYDROSWEEP_TEST_BIN=/path/to/hydrosweep` runs them against another binary (the one before
//! issue 28, where each of them fails).

mod common;
use common::{bin, parts, rows_of_file, text, write_spec, GRID_240};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

fn go(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A small envelope study in the shape of sweeps/hoist_envelope.toml (the same criteria): 2
/// bores x 2 rods x 4 positions x 2 directions = 32 runs in 4 parts.
const ENVELOPE: &str = r#"
name = "seal"
[base]
t_end = 8.0
oil = "ISO VG32"
[[grid]]
bore = [0.25, 0.30]
rod = [0.12, 0.14]
H = { linspace = [2.0, 8.0, 4] }
direction = ["hoist", "lower"]
[criteria]
x_amplitude = { max = 3e-3 }       # m
p_lower_min = { min = -1e5 }       # Pa
[envelope]
design = ["bore", "rod"]
[output]
chunk_runs = 8
"#;

/// A Sobol' study of the cylinder: 64 x (4 + 2) = 384 runs in 4 parts of 96.
const SOBOL: &str = concat!(sobol_cylinder_64!("seal-sobol"), "[output]\nchunk_runs = 96\n");

/// Every file under `dir` (relative path and bytes), sorted: the dataset byte for byte.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let p = e.path();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                walk(root, &p, out);
            } else if t.is_file() {
                out.push((p.strip_prefix(root).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}

/// The dataset's own files (parts, records, manifest), without the lock files, which any
/// writer creates (empty) and leaves.
fn dataset_files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    tree(dir).into_iter().filter(|(p, _)| !p.starts_with(".lock")).collect()
}

fn run_clean(spec: &Path, out: &Path) {
    let o = go(&["run", s(spec), "--out", s(out), "--quiet", "--threads", "2"]);
    assert!(o.status.success(), "clean run: {}", text(&o));
}

fn wait_at_most(mut child: Child, secs: u64, what: &str) -> Output {
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("{what}: still running after {secs} s: {}", text(&o));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Apply `edit` to the manifest's JSON (as a user with a text editor or a script would: no
/// reseal) and return the attacked bytes.
fn attack(out: &Path, edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let p = out.join("hydrosweep.json");
    let mut m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    edit(&mut m);
    let bytes = serde_json::to_vec(&m).unwrap();
    std::fs::write(&p, &bytes).unwrap();
    bytes
}

fn edit_spec(m: &mut serde_json::Value, from: &str, to: &str) {
    let t = m["spec_toml"].as_str().unwrap().to_string();
    assert!(t.contains(from), "the stored spec has no {from:?}");
    m["spec_toml"] = serde_json::json!(t.replacen(from, to, 1));
}

/// Every reader refuses the attacked dataset in `out` (exit 1, naming the manifest), writes
/// nothing, and `run --resume` with the true spec neither rewrites the manifest nor touches a part.
fn assert_refused_everywhere(out: &Path, spec: &Path, attacked: &[u8], clean: &[(PathBuf, Vec<u8>)], what: &str, why: &str) {
    let before = dataset_files(out);
    for args in [vec!["status", s(out)], vec!["status", s(out), "--verify"], vec!["envelope", s(out)]] {
        let o = go(&args);
        assert_eq!(o.status.code(), Some(1), "{what}: {args:?} did not refuse: {}", text(&o));
        assert!(stderr(&o).contains("hydrosweep.json") && stderr(&o).contains(why), "{what}: {args:?}: {}", text(&o));
    }
    // The library's readers too.
    let e = hydrosweep::envelope::envelope(out, &hydrosweep::envelope::Options::default()).unwrap_err();
    assert_eq!(e.exit_code(), 1, "{what}: the envelope API: {e}");
    let e = hydrosweep::runner::status::status_verified(out, true).unwrap_err();
    assert_eq!(e.exit_code(), 1, "{what}: the status API: {e}");
    assert!(!out.join("envelope").exists(), "{what}: envelope wrote from an attacked manifest");
    let o = go(&["run", s(spec), "--out", s(out), "--quiet", "--resume"]);
    assert_eq!(o.status.code(), Some(1), "{what}: --resume with the true spec: {}", text(&o));
    assert!(stderr(&o).contains("hydrosweep.json"), "{what}: {}", text(&o));
    assert_eq!(std::fs::read(out.join("hydrosweep.json")).unwrap(), attacked, "{what}: --resume rewrote the damaged manifest");
    assert_eq!(dataset_files(out), before, "{what}: the readers or --resume changed the dataset");
    // The parts are the clean run's throughout.
    let parts_of = |v: &[(PathBuf, Vec<u8>)]| v.iter().filter(|(p, _)| p.starts_with("runs")).cloned().collect::<Vec<_>>();
    assert_eq!(parts_of(&before), parts_of(clean), "{what}");
}

#[test]
fn an_edited_manifest_is_refused_by_every_reader_and_never_rewritten() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "seal.toml", ENVELOPE);
    let out = d.path().join("E");
    run_clean(&spec, &out);
    let clean = dataset_files(&out);
    let original = std::fs::read(out.join("hydrosweep.json")).unwrap();
    assert!(go(&["status", s(&out), "--verify"]).status.success());

    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let attacks: Vec<(&str, Edit)> = vec![
        ("criterion 3e-3 -> 3e-2", Box::new(|m| edit_spec(m, "max = 3e-3", "max = 3e-2"))),
        ("oil -> oim", Box::new(|m| edit_spec(m, "oil =", "oim ="))),
        ("rod 0.12 -> 0.13", Box::new(|m| edit_spec(m, "0.12", "0.13"))),
        ("t_end 8 -> 9", Box::new(|m| edit_spec(m, "t_end = 8.0", "t_end = 9.0"))),
        (
            "spec_sha256 changed",
            Box::new(|m| {
                let h = m["spec_sha256"].as_str().unwrap();
                let flipped = if h.ends_with('0') { format!("{}1", &h[..63]) } else { format!("{}0", &h[..63]) };
                m["spec_sha256"] = serde_json::json!(flipped);
            }),
        ),
    ];
    for (what, edit) in &attacks {
        let attacked = attack(&out, edit);
        assert_refused_everywhere(&out, &spec, &attacked, &clean, what, "seal");
        std::fs::write(out.join("hydrosweep.json"), &original).unwrap();
        let o = go(&["status", s(&out), "--verify"]);
        assert!(o.status.success(), "{what}: restored: {}", text(&o));
    }

    // An edit of a field outside the dataset's identity (the shard count) breaks the seal too:
    // the readers refuse it, and `--resume` with the dataset's own spec, which describes exactly
    // this dataset, verifies the parts and seals the manifest anew.
    let attacked = attack(&out, |m| m["shards"] = serde_json::json!(2));
    for args in [vec!["status", s(&out), "--verify"], vec!["envelope", s(&out)]] {
        let o = go(&args);
        assert_eq!(o.status.code(), Some(1), "shards 1 -> 2: {args:?}: {}", text(&o));
    }
    assert_eq!(std::fs::read(out.join("hydrosweep.json")).unwrap(), attacked);
    let o = go(&["run", s(&spec), "--out", s(&out), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(out.join("hydrosweep.json")).unwrap(), original, "the resealed manifest is the clean one");
    assert_eq!(dataset_files(&out), clean);

    // An edit that also recomputes spec_sha256 and the seal (hydrosweep's own library used as
    // the attacker's tool): the plan rebuilt from the stored spec no longer has the recorded hash.
    let p = out.join("hydrosweep.json");
    let mut m: hydrosweep::dataset::Manifest = serde_json::from_slice(&original).unwrap();
    m.spec_toml = m.spec_toml.replacen("0.12", "0.13", 1);
    m.spec_sha256 = hydrosweep::study::Spec::parse(&m.spec_toml, "seal.toml").unwrap().sha256;
    let resealed = serde_json::to_vec_pretty(&m.sealed()).unwrap();
    std::fs::write(&p, &resealed).unwrap();
    assert_refused_everywhere(&out, &spec, &resealed, &clean, "resealed rod edit", "inconsistent manifest");

    // --force is the way to start over: the clean dataset again, byte for byte.
    let o = go(&["run", s(&spec), "--out", s(&out), "--quiet", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(dataset_files(&out), clean, "--force after the attack");

    // Criteria stay outside the plan hash: hydrosweep itself changes them (a resume with the
    // new limits), the manifest is sealed anew, and every reader accepts it.
    let looser = write_spec(d.path(), "looser.toml", &ENVELOPE.replace("max = 3e-3", "max = 3e-2"));
    let o = go(&["run", s(&looser), "--out", s(&out), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    let m: hydrosweep::dataset::Manifest = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    assert!(m.spec_toml.contains("max = 3e-2") && m.seal() == hydrosweep::dataset::Seal::Sound);
    assert!(go(&["status", s(&out), "--verify"]).status.success());
    let o = go(&["envelope", s(&out), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("0.03"), "the envelope does not use the new limit: {}", text(&o));
    let parts_now: Vec<_> = parts(&out, "runs").iter().map(|p| std::fs::read(p).unwrap()).collect();
    let parts_clean: Vec<_> = clean.iter().filter(|(p, _)| p.starts_with("runs")).map(|(_, b)| b.clone()).collect();
    assert_eq!(parts_now, parts_clean, "a criteria change recomputed parts");
}

#[test]
fn links_at_the_old_temporary_names_are_never_written_through() {
    let d = tempfile::tempdir().unwrap();
    let victim = d.path().join("victim");
    std::fs::write(&victim, b"victim\n").unwrap();
    // A sensitivity dataset: distribution.parquet, pce.parquet and pce_terms.parquet went through
    // DIR/sensitivity/.NAME.tmp.
    let spec = write_spec(d.path(), "sobol.toml", SOBOL);
    let out = d.path().join("S");
    run_clean(&spec, &out);
    std::fs::create_dir_all(out.join("sensitivity")).unwrap();
    for name in ["indices", "convergence", "distribution", "pce", "pce_terms"] {
        std::os::unix::fs::symlink(&victim, out.join("sensitivity").join(format!(".{name}.parquet.tmp"))).unwrap();
    }
    let o = go(&["analyze", s(&out), "--pce", "--outputs", "x_amplitude,f_sim", "--resamples", "50"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(&victim).unwrap(), b"victim\n", "analyze wrote through a planted link");
    for name in ["indices", "distribution", "pce", "pce_terms"] {
        let p = out.join("sensitivity").join(format!("{name}.parquet"));
        assert!(!rows_of_file(&p).is_empty(), "{name}.parquet");
    }
    // Two analyses at once: each writes through a private directory of its own, and the files
    // are those of one analysis alone.
    let alone: Vec<_> = ["indices", "distribution", "pce"].iter().map(|n| rows_of_file(&out.join("sensitivity").join(format!("{n}.parquet")))).collect();
    let spawn = || bin().args(["analyze", s(&out), "--pce", "--outputs", "x_amplitude,f_sim", "--resamples", "50"]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let (a, b) = (spawn(), spawn());
    for c in [a, b] {
        let o = wait_at_most(c, 120, "concurrent analyze");
        assert!(o.status.success(), "{}", text(&o));
    }
    let both: Vec<_> = ["indices", "distribution", "pce"].iter().map(|n| rows_of_file(&out.join("sensitivity").join(format!("{n}.parquet")))).collect();
    assert_eq!(both, alone, "two concurrent analyses mixed their files");
    let leftovers: Vec<_> = std::fs::read_dir(out.join("sensitivity"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(".hydrosweep"))
        .collect();
    assert!(leftovers.is_empty(), "private directories left behind: {leftovers:?}");

    // The envelope's file too.
    let spec = write_spec(d.path(), "seal.toml", ENVELOPE);
    let out = d.path().join("E");
    run_clean(&spec, &out);
    std::fs::create_dir_all(out.join("envelope")).unwrap();
    std::os::unix::fs::symlink(&victim, out.join("envelope").join(".envelope.parquet.tmp")).unwrap();
    let o = go(&["envelope", s(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(&victim).unwrap(), b"victim\n", "envelope wrote through a planted link");
    // A linked envelope/ or sensitivity/ directory is refused.
    std::fs::remove_dir_all(out.join("envelope")).unwrap();
    let elsewhere = d.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("envelope")).unwrap();
    let o = go(&["envelope", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(stderr(&o).contains("symbolic link"), "{}", text(&o));
    assert!(std::fs::read_dir(&elsewhere).unwrap().next().is_none(), "envelope wrote through a linked directory");
}

#[test]
fn cleanup_never_follows_a_linked_tmp_nor_trusts_a_name() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "small.toml", GRID_240);
    let out = d.path().join("D");
    run_clean(&spec, &out);
    let host = hydrosweep::dataset::layout::host_name();
    let clean = dataset_files(&out);

    // The attack as written: DIR/.tmp is a link to the victim's directory.
    std::fs::remove_dir_all(out.join(".tmp")).unwrap();
    let victim = d.path().join("V");
    let dead = victim.join(format!("{host}-999999-abc"));
    std::fs::create_dir_all(&dead).unwrap();
    std::fs::write(dead.join("file"), b"x\n").unwrap();
    std::os::unix::fs::symlink(&victim, out.join(".tmp")).unwrap();
    for extra in [&["--resume"][..], &["--force"][..]] {
        let mut args = vec!["run", s(&spec), "--out", s(&out), "--quiet"];
        args.extend_from_slice(extra);
        let o = go(&args);
        assert_eq!(o.status.code(), Some(1), "{extra:?}: {}", text(&o));
        assert!(stderr(&o).contains(".tmp") && stderr(&o).contains("symbolic link"), "{extra:?}: {}", text(&o));
        assert_eq!(std::fs::read(dead.join("file")).unwrap(), b"x\n", "{extra:?}: the victim's file");
        assert_eq!(tree(&victim).len(), 1, "{extra:?}: the victim's directory changed");
    }
    // status and the readers refuse nothing for a link they do not write in, but run does:
    // with the link gone the dataset resumes as it was.
    std::fs::remove_file(out.join(".tmp")).unwrap();
    assert!(go(&["run", s(&spec), "--out", s(&out), "--quiet", "--resume"]).status.success());

    // A linked runs/ is refused the same way (nothing is read, moved or deleted through it).
    let elsewhere = d.path().join("R");
    std::fs::rename(out.join("runs"), &elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("runs")).unwrap();
    let inside = tree(&elsewhere);
    for extra in ["--resume", "--force"] {
        let o = go(&["run", s(&spec), "--out", s(&out), "--quiet", extra]);
        assert_eq!(o.status.code(), Some(1), "{extra}: {}", text(&o));
        assert_eq!(tree(&elsewhere), inside, "{extra}: the linked runs/ changed");
    }
    std::fs::remove_file(out.join("runs")).unwrap();
    std::fs::rename(&elsewhere, out.join("runs")).unwrap();

    // A real .tmp: a directory named like a dead owner's but without an owner file is kept; one
    // whose owner file names a dead process of this host is removed.
    let unowned = out.join(".tmp").join(format!("{host}-999999-abc"));
    std::fs::create_dir_all(&unowned).unwrap();
    std::fs::write(unowned.join("file"), b"x\n").unwrap();
    let owned = out.join(".tmp").join(format!("{host}-999998-def"));
    std::fs::create_dir_all(&owned).unwrap();
    std::fs::write(owned.join("owner"), format!("host={host} pid=999998\n")).unwrap();
    let o = go(&["run", s(&spec), "--out", s(&out), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(unowned.join("file")).unwrap(), b"x\n", "a directory without an owner file was deleted");
    assert!(!owned.exists(), "the directory of a provably dead owner was kept");
    std::fs::remove_dir_all(&unowned).unwrap();
    assert_eq!(dataset_files(&out), clean);
}

/// Every file under `out/.damaged` (relative path and bytes).
fn damaged(out: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    tree(&out.join(".damaged"))
}

#[test]
fn force_moves_what_is_not_hydrosweeps_aside_and_says_so() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "small.toml", GRID_240);
    let reference = d.path().join("ref");
    run_clean(&spec, &reference);

    // The attack as written: a user's file in runs/ of a directory without a manifest.
    let out = d.path().join("D");
    std::fs::create_dir_all(out.join("runs")).unwrap();
    std::fs::write(out.join("runs/user.csv"), b"x\n").unwrap();
    let o = go(&["run", s(&spec), "--out", s(&out), "--threads", "2", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(stderr(&o).contains("user.csv") && stderr(&o).contains(".damaged"), "--force did not say what it moved: {}", text(&o));
    let kept = damaged(&out);
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert!(kept[0].0.to_string_lossy().contains("user.csv") && kept[0].1 == b"x\n", "{kept:?}");
    assert_eq!(rows_all(&out), rows_all(&reference));

    // A dataset of another spec with a user's notes beside its parts: --force deletes the parts
    // its records name and moves the notes.
    let other = write_spec(d.path(), "other.toml", &GRID_240.replace("t_end = 8.0", "t_end = 9.0"));
    let out = d.path().join("F");
    run_clean(&other, &out);
    std::fs::write(out.join("runs/notes.txt"), b"my notes\n").unwrap();
    std::fs::create_dir_all(out.join(".index/runs")).unwrap();
    std::fs::write(out.join(".index/runs/mine.json"), b"{}\n").unwrap();
    let o = go(&["run", s(&spec), "--out", s(&out), "--threads", "2", "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    let kept: Vec<_> = damaged(&out).into_iter().map(|(p, b)| (p.file_name().unwrap().to_string_lossy().to_string(), b)).collect();
    assert!(kept.iter().any(|(n, b)| n.contains("notes.txt") && b == b"my notes\n"), "{kept:?}");
    assert!(kept.iter().any(|(n, b)| n.contains("mine.json") && b == b"{}\n"), "{kept:?}");
    assert_eq!(kept.len(), 2, "--force kept hydrosweep's own parts of the old spec: {kept:?}");
    assert!(stderr(&o).contains("notes.txt"), "{}", text(&o));
    assert_eq!(rows_all(&out), rows_all(&reference));
}

/// Every row of the runs table.
fn rows_all(out: &Path) -> Vec<Vec<String>> {
    common::rows(out, "runs")
}

#[test]
fn count_flags_are_bounded_and_the_budget_takes_every_unit_it_names() {
    for (args, flag, range) in [
        (vec!["bench", "--runs", "9223372036854775807"], "--runs", "[1, 1000000]"),
        (vec!["bench", "--repeat", "18446744073709551615"], "--repeat", "[1, 100]"),
    ] {
        let o = go(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(stderr(&o).contains(flag) && stderr(&o).contains(range), "{args:?}: {}", text(&o));
    }
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "small.toml", GRID_240);
    let out = d.path().join("D");
    let o = go(&["run", s(&spec), "--out", s(&out), "--quiet", "--memory-budget", "1EiB"]);
    assert!(o.status.success(), "--memory-budget 1EiB: {}", text(&o));
    let o = go(&["run", s(&spec), "--out", s(&d.path().join("D2")), "--quiet", "--memory-budget", "16EiB"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("[1MiB, 16EiB)"), "{}", text(&o));
    let sobol = write_spec(d.path(), "sobol.toml", SOBOL);
    let s_out = d.path().join("S");
    run_clean(&sobol, &s_out);
    let o = go(&["analyze", s(&s_out), "--resamples", "1000000000000"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(stderr(&o).contains("--resamples") && stderr(&o).contains("[0, 1000000]"), "{}", text(&o));
    assert!(!s_out.join("sensitivity").exists());
}

/// Spawn with SIGINT and SIGTERM blocked: a signal sent before the child has installed its
/// handler waits until the handler is in place (the child unblocks them itself).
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

#[test]
fn a_complete_dataset_signalled_during_resume_is_complete_and_exit_0() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "small.toml", GRID_240);
    let out = d.path().join("D");
    run_clean(&spec, &out);
    let clean = dataset_files(&out);
    for ms in [0u64, 2, 10, 30] {
        let child = spawn_masked(&["run", s(&spec), "--out", s(&out), "--resume", "--threads", "2"]);
        std::thread::sleep(Duration::from_millis(ms));
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let o = wait_at_most(child, 60, "resume of a complete dataset");
        assert_eq!(o.status.code(), Some(0), "SIGTERM at {ms} ms: {}", text(&o));
        // At 0 ms the signal is provably seen (it waits for the handler); later ones may come
        // after the run has finished its work, when there is nothing left to say.
        if ms == 0 {
            assert!(stderr(&o).contains("a stop was asked for") && stderr(&o).contains("it is complete"), "SIGTERM at {ms} ms: {}", text(&o));
        }
        assert_eq!(dataset_files(&out), clean, "SIGTERM at {ms} ms");
    }
}

#[test]
fn a_signal_during_the_pce_fits_is_exit_130_and_nothing_written() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "sobol.toml", SOBOL);
    let out = d.path().join("S");
    run_clean(&spec, &out);
    let before = dataset_files(&out);
    for signal in [libc::SIGINT, libc::SIGTERM] {
        // The test build's gate creates G when the first fit is under way and holds it there
        // until the signal has arrived: the signal provably lands inside a fit.
        let gate = d.path().join(format!("gate-{signal}"));
        let child = bin()
            .args(["analyze", s(&out), "--pce"])
            .env("HYDROSWEEP_FAULT", format!("pce_gate:{}", gate.display()))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        while !gate.exists() {
            assert!(t0.elapsed() < Duration::from_secs(120), "the PCE fit never started (signal {signal})");
            std::thread::sleep(Duration::from_millis(5));
        }
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as i32, signal) };
        let o = wait_at_most(child, 60, "analyze --pce after a signal");
        assert_eq!(o.status.code(), Some(130), "signal {signal}: {}", text(&o));
        assert!(stderr(&o).contains("interrupted"), "signal {signal}: {}", text(&o));
        assert!(!out.join("sensitivity").exists(), "signal {signal}: analyze wrote files after the signal");
        assert_eq!(dataset_files(&out), before, "signal {signal}");
    }
}
