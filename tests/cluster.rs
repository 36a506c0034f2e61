//! Shards as the schedulers start them: the exact environment of a Slurm array task (also one
//! resubmitted alone) and of a retried Kubernetes Indexed-Job pod, refusals of ambiguous
//! combinations, and shards joining one directory. These run the real binary; the real Slurm
//! cluster is `scripts/test-slurm`.

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// 240 runs in 12 chunks of 20: chunk K belongs to shard K mod 4 (tests/common).
const SPEC: &str = GRID_240;

/// 9,600 runs in 96 chunks of 100 (24 per shard of 4): long enough to kill one shard mid-way.
const LONG_SPEC: &str = GRID_9600;

const SCHEDULER_VARS: [&str; 5] =
    ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX", "SLURM_ARRAY_TASK_COUNT", "JOB_COMPLETION_INDEX"];

/// `hydrosweep ARGS` with exactly the scheduler variables `env` (none inherited).
fn sched(args: &[&str], env: &[(&str, &str)]) -> Command {
    let mut c = bin();
    c.args(args);
    for v in SCHEDULER_VARS {
        c.env_remove(v);
    }
    c.envs(env.iter().copied());
    c
}

/// The environment Slurm gives task `id` of `--array=min-max` (contiguous).
fn slurm_env(id: usize, min: usize, max: usize) -> Vec<(&'static str, String)> {
    vec![
        ("SLURM_ARRAY_TASK_ID", id.to_string()),
        ("SLURM_ARRAY_TASK_MIN", min.to_string()),
        ("SLURM_ARRAY_TASK_MAX", max.to_string()),
        ("SLURM_ARRAY_TASK_COUNT", (max - min + 1).to_string()),
    ]
}

fn refs<'a>(v: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    v.iter().map(|(k, s)| (*k, s.as_str())).collect()
}

/// The chunk indices of `DIR/runs`.
fn chunks(dir: &Path) -> Vec<usize> {
    parts(dir, "runs")
        .iter()
        .filter_map(|p| p.file_name()?.to_str()?.strip_prefix("part-")?.strip_suffix(".parquet")?.parse().ok())
        .collect()
}

/// The single-process dataset of `spec` in `dir/single`.
fn single(dir: &Path, spec: &Path) -> Vec<Vec<String>> {
    let out = dir.join("single");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    rows(&out, "runs")
}

/// `hydrosweep status DIR`: exit code and the `missing` column of shard `I/N` rows.
fn status(dir: &Path) -> (Option<i32>, String) {
    let o = run(&["status", dir.to_str().unwrap()]);
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned())
}

fn missing_of(report: &str, shard: &str) -> u64 {
    let line = report.lines().find(|l| l.split_whitespace().next() == Some(shard)).unwrap_or_else(|| panic!("no {shard} in {report}"));
    line.split_whitespace().last().unwrap().parse().unwrap()
}

#[test]
fn slurm_task_resubmitted_alone_runs_its_original_shard() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let want = single(d.path(), &spec);
    let out = d.path().join("out");
    let run_args = ["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--shard", "auto"];
    // --array=0-3 without SHARDS: tasks 0, 1 and 3 run; task 2 is lost.
    for id in [0, 1, 3] {
        let o = sched(&run_args, &refs(&slurm_env(id, 0, 3))).output().unwrap();
        assert!(o.status.success(), "task {id}: {}", text(&o));
    }
    assert_eq!(chunks(&out), [0, 1, 3, 4, 5, 7, 8, 9, 11]);
    let (code, report) = status(&out);
    assert_eq!(code, Some(3), "{report}");
    assert_eq!(missing_of(&report, "2/4"), 60, "{report}");
    // `SHARDS=4 sbatch --array=2 ...`: the exact environment of a singleton array.
    let env = [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "2"), ("SLURM_ARRAY_TASK_MAX", "2"), ("SLURM_ARRAY_TASK_COUNT", "1")];
    let mut args = run_args.to_vec();
    args.extend(["--shards", "4"]);
    let o = sched(&args, &env).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("runs: 60 done (0 already present, 60 in this shard's plan)"), "{}", text(&o));
    assert_eq!(chunks(&out), (0..12).collect::<Vec<_>>());
    let (code, report) = status(&out);
    assert_eq!(code, Some(0), "{report}");
    assert_eq!(rows(&out, "runs"), want);
    // The same singleton without SHARDS cannot know the split: refused, naming --shards.
    let o = sched(&run_args, &env).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--shards") && text(&o).contains("--array=2"), "{}", text(&o));
}

#[test]
fn slurm_and_kubernetes_environments_map_to_shards() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let s = spec.to_str().unwrap();
    // (environment, --shards, the chunks that shard writes)
    let cases: Vec<(Vec<(&'static str, String)>, Option<&str>, Vec<usize>)> = vec![
        // --array=0-3, task 1: shard 1/4.
        (slurm_env(1, 0, 3), None, vec![1, 5, 9]),
        // The same with SHARDS=4.
        (slurm_env(1, 0, 3), Some("4"), vec![1, 5, 9]),
        // --array=1,3 resubmitted with SHARDS=4, task 3 (MIN 1, MAX 3, COUNT 2): shard 3/4.
        (
            vec![("SLURM_ARRAY_TASK_ID", "3".into()), ("SLURM_ARRAY_TASK_MIN", "1".into()), ("SLURM_ARRAY_TASK_MAX", "3".into()), ("SLURM_ARRAY_TASK_COUNT", "2".into())],
            Some("4"),
            vec![3, 7, 11],
        ),
        // --array=0-1 of a 2-shard split: shard 0/2.
        (slurm_env(0, 0, 1), None, vec![0, 2, 4, 6, 8, 10]),
        // Kubernetes, index 2 of 4 completions.
        (vec![("JOB_COMPLETION_INDEX", "2".into())], Some("4"), vec![2, 6, 10]),
    ];
    for (i, (env, shards, want)) in cases.into_iter().enumerate() {
        let out = d.path().join(format!("o{i}"));
        let mut args = vec!["run", s, "--out", out.to_str().unwrap(), "--quiet", "--shard", "auto"];
        if let Some(n) = shards {
            args.extend(["--shards", n]);
        }
        let o = sched(&args, &refs(&env)).output().unwrap();
        assert!(o.status.success(), "case {i} {env:?}: {}", text(&o));
        assert_eq!(chunks(&out), want, "case {i} {env:?}");
    }
}

#[test]
fn ambiguous_scheduler_environments_exit_2_and_write_nothing() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let s = spec.to_str().unwrap();
    let singleton2 = slurm_env(2, 2, 2);
    let cases: Vec<(&str, Vec<(&'static str, String)>, Option<&str>, &str)> = vec![
        ("singleton without --shards", singleton2.clone(), None, "--shards"),
        ("singleton 0 without --shards", slurm_env(0, 0, 0), None, "--shards"),
        ("--array=1-4 without --shards", slurm_env(2, 1, 4), None, "0..3"),
        ("--array=1-4 with --shards 4, task 1", slurm_env(1, 1, 4), Some("4"), "--array=0-3"),
        ("singleton 5 with --shards 4", slurm_env(5, 5, 5), Some("4"), "--array=0-3"),
        (
            "--array=0-6:2 without --shards",
            vec![("SLURM_ARRAY_TASK_ID", "2".into()), ("SLURM_ARRAY_TASK_MIN", "0".into()), ("SLURM_ARRAY_TASK_MAX", "6".into()), ("SLURM_ARRAY_TASK_COUNT", "4".into())],
            None,
            "0..6",
        ),
        ("task ID without MIN/MAX/COUNT", vec![("SLURM_ARRAY_TASK_ID", "1".into())], None, "--shards"),
        ("Slurm and Kubernetes at once", {
            let mut e = slurm_env(1, 0, 3);
            e.push(("JOB_COMPLETION_INDEX", "1".into()));
            e
        }, Some("4"), "JOB_COMPLETION_INDEX"),
        ("completion index 4 of 4", vec![("JOB_COMPLETION_INDEX", "4".into())], Some("4"), "completions"),
        ("--shards 0", slurm_env(1, 0, 3), Some("0"), "--shards"),
        ("no scheduler", vec![], Some("4"), "JOB_COMPLETION_INDEX"),
    ];
    for (what, env, shards, needle) in cases {
        let out = d.path().join("never");
        let mut args = vec!["run", s, "--out", out.to_str().unwrap(), "--quiet", "--resume", "--shard", "auto"];
        if let Some(n) = shards {
            args.extend(["--shards", n]);
        }
        let o = sched(&args, &refs(&env)).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{what}: {}", text(&o));
        assert!(text(&o).contains(needle), "{what}: expected {needle:?} in {}", text(&o));
        assert!(!out.exists(), "{what}: wrote {out:?}");
    }
}

#[test]
#[cfg_attr(not(feature = "fault-injection"), ignore = "needs the fault-injection hook: cargo test --features fault-injection (as scripts/test-all runs)")]
fn kubernetes_retried_pod_finishes_its_shard() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", LONG_SPEC);
    let want = single(d.path(), &spec);
    assert_eq!(want.len(), 9600);
    let out = d.path().join("data");
    // The container args of sweeps/cluster/k8s-indexed-job.yaml, with 4 completions.
    let args = ["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--shard", "auto", "--shards", "4", "--threads", "1", "--quiet"];
    let pod = |index: &str, env: &[(&str, &str)]| {
        let mut e = vec![("JOB_COMPLETION_INDEX", index)];
        e.extend_from_slice(env);
        sched(&args, &e).spawn().unwrap()
    };
    // Pod 2 dies (SIGABRT, as abruptly as the kubelet's SIGKILL) right after its second part,
    // chunk 6 (shard 2 owns chunks 2, 6, 10, ...): a kill at a known point, not a race with a
    // timer (the hook exists only in builds with the `fault-injection` feature, as the suite's).
    let mut pods: Vec<_> = (0..4).map(|i| if i == 2 { pod("2", &[("HYDROSWEEP_FAULT", "after_part:6")]) } else { pod(&i.to_string(), &[]) }).collect();
    let killed = pods[2].wait().unwrap();
    assert!(!killed.success() && killed.code().is_none(), "pod 2 was to die by a signal: {killed:?}");
    for (i, p) in pods.iter_mut().enumerate() {
        if i != 2 {
            assert!(p.wait().unwrap().success(), "pod {i}");
        }
    }
    let (code, report) = status(&out);
    assert_eq!(code, Some(3), "{report}");
    let lost = missing_of(&report, "2/4");
    // Its two parts (200 runs) are kept; the other 22 of its 24 chunks are missing.
    assert_eq!(lost, 2200, "{report}");
    for i in ["0/4", "1/4", "3/4"] {
        assert_eq!(missing_of(&report, i), 0, "{report}");
    }
    // The retried pod: the same index, the same args, a new process; the killed one's private
    // temporary directory is still under .tmp/.
    let o = sched(&args[..args.len() - 1], &[("JOB_COMPLETION_INDEX", "2")]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(&format!("runs: {lost} done ({} already present, 2400 in this shard's plan)", 2400 - lost)), "{}", text(&o));
    let (code, report) = status(&out);
    assert_eq!(code, Some(0), "{report}");
    assert_eq!(rows(&out, "runs"), want);
}

#[test]
fn shards_started_by_hand_join_one_directory_without_resume() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SPEC);
    let s = spec.to_str().unwrap();
    let want = single(d.path(), &spec);
    let out = d.path().join("shared");
    let o_ = out.to_str().unwrap();
    // `--shard 0/4` … `--shard 3/4` at once, no --resume.
    let children: Vec<_> = (0..4).map(|i| bin().args(["run", s, "--out", o_, "--quiet", "--threads", "1", "--shard", &format!("{i}/4")]).spawn().unwrap()).collect();
    for (i, mut c) in children.into_iter().enumerate() {
        assert!(c.wait().unwrap().success(), "shard {i}/4");
    }
    assert_eq!(rows(&out, "runs"), want);
    assert_eq!(status(&out).0, Some(0));

    // One after the other into a fresh directory: every shard joins while its own parts are absent.
    let seq = d.path().join("seq");
    for i in [2, 0] {
        let o = run(&["run", s, "--out", seq.to_str().unwrap(), "--quiet", "--shard", &format!("{i}/4")]);
        assert!(o.status.success(), "{}", text(&o));
    }
    // A shard whose own parts are there is continued only with --resume.
    let o = run(&["run", s, "--out", seq.to_str().unwrap(), "--quiet", "--shard", "2/4"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("3 part(s) of shard 2/4") && text(&o).contains("--resume"), "{}", text(&o));
    // A different split, or the whole plan, is not a join either.
    let o = run(&["run", s, "--out", seq.to_str().unwrap(), "--quiet", "--shard", "1/2"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("split into 4 shard(s), not 2") && text(&o).contains("--resume"), "{}", text(&o));
    let o = run(&["run", s, "--out", seq.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--resume"), "{}", text(&o));
    // A different spec is still refused, sharded or not.
    let other = write_spec(d.path(), "o.toml", &SPEC.replace("t_end = 8.0", "t_end = 9.0"));
    let o = run(&["run", other.to_str().unwrap(), "--out", seq.to_str().unwrap(), "--quiet", "--shard", "1/4"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("different spec"), "{}", text(&o));
    assert_eq!(chunks(&seq), [0, 2, 4, 6, 8, 10]);
    for i in [1, 3] {
        let o = run(&["run", s, "--out", seq.to_str().unwrap(), "--quiet", "--shard", &format!("{i}/4")]);
        assert!(o.status.success(), "{}", text(&o));
    }
    assert_eq!(rows(&seq, "runs"), want);
}
