//! The library's entry point of a run, [`hydrosweep::Study`]: the example runs, a study's
//! refusals are typed with the CLI's exit codes, the spec's line numbers come from the parsed
//! spec, and a dataset's identity (plan sha256) is unchanged by the lines the spec now carries.

#[path = "../examples/run_study.rs"]
mod run_study;

use hydrosweep::error::Error;
use hydrosweep::runner::Progress;
use hydrosweep::study::Spec;
use hydrosweep::Study;

#[test]
fn the_example_runs_a_study_and_reads_it_back() {
    let rows = run_study::run().expect("the example runs");
    assert_eq!(rows.iter().map(|r| r.0).collect::<Vec<_>>(), vec![0, 1, 2, 3]);
    for (id, f_lin, f_sim, x) in &rows {
        // The hold oscillates at the linear prediction (docs/MODEL.md), a few Hz.
        assert!(*f_lin > 1.0 && *f_lin < 20.0, "run {id}: f_d_lin {f_lin}");
        assert!((f_sim / f_lin - 1.0).abs() < 1e-3, "run {id}: f_sim {f_sim} against f_d_lin {f_lin}");
        assert!(*x > 0.0 && x.is_finite(), "run {id}: x_amplitude {x}");
    }
    // The oil spring is softest at mid-stroke: the hold's frequency is lowest at H = 5 m
    // (about 3.72 Hz), hoisting or lowering alike.
    assert!(rows[1].1 < rows[0].1 && rows[1].1 < rows[2].1, "{rows:?}");
    assert!((rows[1].1 - 3.72).abs() < 0.01 && (rows[3].1 - 3.72).abs() < 0.05, "{rows:?}");
}

#[test]
fn a_study_resumes_and_refuses_with_the_clis_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let study = || Study::from_spec_text(run_study::SPEC, "example.toml").unwrap().threads(1).progress(Progress::Quiet);
    let first = study().run(&out).unwrap();
    assert_eq!((first.runs_planned, first.runs_done, first.runs_skipped, first.chunks_written), (4, 4, 0, 1));
    // The same study again without resume is refused (exit 2, naming --out); with it, a no-op.
    let again = study().run(&out).unwrap_err();
    assert!(matches!(&again, Error::Flag { flag, .. } if flag == "--out"), "{again}");
    assert_eq!(again.exit_code(), 2);
    let resumed = study().resume(true).run(&out).unwrap();
    assert_eq!((resumed.runs_done, resumed.runs_skipped, resumed.chunks_written), (0, 4, 0));
    // More shards than runs.
    let e = study().shard(hydrosweep::runner::Shard { index: 0, count: 5 }).run(dir.path().join("e")).unwrap_err();
    assert!(matches!(&e, Error::Flag { flag, .. } if flag == "--shard"), "{e}");
    // A spec error is a typed spec error naming the key.
    let e = Study::from_spec_text("name = \"x\"\n[[grid]]\nH = [5]\ndirection = [\"sideways\"]\n", "bad.toml").unwrap_err();
    assert!(matches!(&e, Error::Spec(s) if s.key.as_deref() == Some("grid[0].direction")), "{e}");
}

#[test]
fn the_sample_dt_refusal_points_at_the_key_in_the_parsed_spec() {
    // A multi-line description with a line that starts with `sample_dt`: a search of the text
    // would point there (line 4); the key is on line 10.
    let text = "name = \"ts\"\ndescription = \"\"\"\nwhy this step:\nsample_dt is far too fine here\n\"\"\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[output]\nsample_dt = 1e-9\ntimeseries = true\n";
    let e = Study::from_spec_text(text, "ts.toml").unwrap().progress(Progress::Quiet).run(tempfile::tempdir().unwrap().path().join("o")).unwrap_err();
    match &e {
        Error::Spec(s) => {
            assert_eq!((s.line, s.key.as_deref()), (Some(10), Some("output.sample_dt")), "{e}");
        }
        other => panic!("{other}"),
    }
    assert_eq!(e.exit_code(), 2);
    // The same for chunk_runs over the memory budget.
    let text = "name = \"ts\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[output]\ntimeseries = true\nsample_dt = 0.001\n\nchunk_runs = 500\n";
    let e = Study::from_spec_text(text, "ts.toml").unwrap().memory_budget(64 << 20).run(tempfile::tempdir().unwrap().path().join("o")).unwrap_err();
    assert!(matches!(&e, Error::Spec(s) if s.line == Some(9) && s.key.as_deref() == Some("output.chunk_runs")), "{e}");
}

#[test]
fn the_plan_identity_is_that_of_the_specs_without_lines() {
    // sweeps/paper.toml's plan sha256 as the binary of 5b3a837 (before the spec carried the
    // lines of sample_dt and chunk_runs) wrote it into the dataset's manifest.
    let spec = Spec::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/paper.toml")).unwrap();
    assert_eq!(spec.output.sample_dt_line, Some(23));
    assert_eq!(spec.plan_sha256(false), "fbbfb100fee2da930f4a56c6fef10eb5b4d93a3c1ef132da8669b9c5ed9b65fa");
    // Moving sample_dt to another line does not change the plan.
    let moved = spec.text.replace("[output]\n", "[output]\n\n\n");
    let moved = Spec::parse(&moved, "paper.toml").unwrap();
    assert_ne!(moved.output.sample_dt_line, spec.output.sample_dt_line);
    assert_eq!(moved.plan_sha256(false), spec.plan_sha256(false));
}
