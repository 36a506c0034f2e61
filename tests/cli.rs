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
    assert!(v["f_sim"].as_f64().unwrap() > 3.0);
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
