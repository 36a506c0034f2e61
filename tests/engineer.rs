//! The silent mistakes of issue 11, each now loud: implausible values, no-extrema amplitudes,
//! `plan` and `run` agreeing, resume that follows the plan (not the text), and Ctrl-C.

mod common;

use common::{bin, parts, rows, rows_of_file, run, text, write_spec};

fn case(sets: &[&str], extra: &[&str]) -> std::process::Output {
    let mut args = vec!["case", "--H", "5", "--direction", "hoist", "--json"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    run(&args)
}

#[test]
fn implausible_values_are_refused_with_a_hint_unless_allowed() {
    for (set, hint) in [
        ("bore=300", "did you mean millimetres?"),
        ("mass=50", "did you mean tonnes?"),
        ("bulk_modulus=1.5e4", "did you mean bar?"),
        ("speed=2", ""), // 2 m/s: implausible (but also a stop outside the stroke: see below)
    ] {
        let o = case(&[set], &[]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(hint) && (err.contains("plausible range") || err.contains("outside the allowed range")), "{set}: {err}");
    }
    // The unit is named with the value, and the way out is given.
    let err = String::from_utf8_lossy(&case(&["bore=300", "rod=200"], &[]).stderr).to_string();
    assert!(err.contains("`bore` = 300 m") && err.contains("--allow-implausible"), "{err}");
    // Allowed: it runs (and shows the nonsense frequency the issue found).
    let o = case(&["bore=300", "rod=200"], &["--allow-implausible"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("\"f_d_lin\": 3721.7"), "{}", text(&o));
    // Hard physical limits stay errors whatever the flag.
    let o = case(&["rod=0.4"], &["--allow-implausible"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the rod must be thinner than the bore"));
}

#[test]
fn a_spec_with_an_implausible_value_names_its_line_unless_it_allows_them() {
    let d = tempfile::tempdir().unwrap();
    let body = "name = \"mm\"\n[base]\nH = 5\ndirection = \"hoist\"\n[[grid]]\nbore = [0.3, 300]\n";
    let spec = write_spec(d.path(), "mm.toml", body);
    let out = d.path().join("out");
    for args in [vec!["plan", spec.to_str().unwrap()], vec!["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("mm.toml:6: key `grid[0].bore`") && err.contains("did you mean millimetres?"), "{err}");
    }
    assert!(!out.exists());
    // `allow_implausible = true` lets it through to the hard check (rod 0.2 < bore 300: valid).
    let spec = write_spec(d.path(), "ok.toml", &format!("allow_implausible = true\n{body}"));
    assert!(run(&["plan", spec.to_str().unwrap()]).status.success());
    let spec = write_spec(d.path(), "flag.toml", body);
    assert!(run(&["plan", spec.to_str().unwrap(), "--allow-implausible"]).status.success());
}

/// x(t) of a case's time series (columns run_id, t, x, ...), as (t, x) pairs.
fn series_x(path: &std::path::Path) -> Vec<(f64, f64)> {
    let f = |s: &str| f64::from_bits(u64::from_str_radix(s, 16).unwrap());
    rows_of_file(path).iter().map(|r| (f(&r[1]), f(&r[2]))).collect()
}

#[test]
fn a_swing_without_two_extrema_has_its_size_and_rest_position() {
    // MODEL.md choice 3 (model version 11). Seal friction of 50 kN stops the piston dead after
    // one overshoot: x_center is where it rests, x(t_end), and x_amplitude the overshoot past
    // it, checked against the time series sampled at 0.1 ms.
    let d = tempfile::tempdir().unwrap();
    let ts = d.path().join("stuck.parquet");
    let o = case(&["friction_coulomb=50000", "air_fraction=0.005"], &["--timeseries", ts.to_str().unwrap(), "--sample-dt", "1e-4"]);
    assert!(o.status.success(), "{}", text(&o));
    let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let xs = series_x(&ts);
    let x_end = xs.last().unwrap().1;
    let x_max = xs.iter().filter(|(t, _)| *t >= 5.0).map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let (amp, center) = (out["x_amplitude"].as_f64().unwrap(), out["x_center"].as_f64().unwrap());
    assert!((center - x_end).abs() < 1e-9, "{out}: x(t_end) = {x_end}");
    assert!(amp > 1e-4 && (amp - (x_max - x_end)).abs() < 1e-6 * amp.max(1e-3), "{out}: overshoot {} from the series", x_max - x_end);
    assert!(out["f_sim"].is_null(), "{out}");
    assert!(out["message"].as_str().unwrap().contains("(1 maxima, 0 minima of x)"), "{out}");
    // 20 kN: no overshoot at all. Amplitude 0, at rest from the stop on.
    let o = case(&["friction_coulomb=20000", "air_fraction=0.005"], &[]);
    let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((out["x_amplitude"].as_f64(), out["t_settle"].as_f64()), (Some(0.0), Some(0.0)), "{out}");
    assert!(out["x_center"].as_f64().is_some_and(f64::is_finite), "{out}");
    // bar typed for Pa: E = 1.5e4 Pa makes the hold a slow creep (78 s period, 10 s record)
    // still moving at t_end: no overshoot (x_amplitude 0), but no rest position either.
    let o = case(&["bulk_modulus=1.5e4"], &["--allow-implausible"]);
    assert!(o.status.success(), "{}", text(&o));
    let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(out["x_amplitude"].as_f64(), Some(0.0), "{out}");
    for null in ["x_center", "position_error", "t_settle", "f_sim", "zeta_sim"] {
        assert!(out[null].is_null(), "{null} in {out}");
    }
    assert!(out["message"].as_str().unwrap().contains("still moving at t_end"), "{out}");
    // An ordinary case has both extrema and a finite amplitude, and no message.
    let o = case(&[], &[]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!out.contains("\"x_amplitude\": null") && out.contains("\"message\": \"\""), "{out}");
}

#[test]
fn plan_refuses_what_run_refuses() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "fine.toml", "name = \"x\"\n[base]\nH = 5\ndirection = \"hoist\"\n[[grid]]\n[output]\ntimeseries = true\nsample_dt = 1e-7\n");
    let out = d.path().join("out");
    let (p, r) = (run(&["plan", spec.to_str().unwrap()]), run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    assert_eq!((p.status.code(), r.status.code()), (Some(2), Some(2)), "{}\n{}", text(&p), text(&r));
    assert_eq!(String::from_utf8_lossy(&p.stderr), String::from_utf8_lossy(&r.stderr), "plan and run give different errors");
    // And `case` has the same limit: at most 1e7 samples per run.
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--timeseries", out.join("t.parquet").to_str().unwrap(), "--sample-dt", "1e-7"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("10000000 samples per run"), "{}", text(&o));
    // status on a missing directory is bad input (2), not a machine failure (1).
    assert_eq!(run(&["status", d.path().join("nope").to_str().unwrap()]).status.code(), Some(2));
}

const SPEC: &str = "name = \"r\"\n# a comment\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = { linspace = [0.5, 9.5, 40] }\n[output]\nchunk_runs = 4\n";

#[test]
fn a_comment_or_layout_edit_resumes_and_a_real_change_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let spec = write_spec(d.path(), "a.toml", SPEC);
    assert!(run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).status.success());
    let before = rows(&out, "runs");
    // Comments, blank lines, spacing and the name: the same plan.
    let edited = write_spec(d.path(), "b.toml", &SPEC.replace("# a comment", "# another comment\n\n").replace("H = {", "H   =   {").replace("name = \"r\"", "name = \"renamed\""));
    let o = run(&["run", edited.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("runs: 0 done (40 already present"), "{}", text(&o));
    assert_eq!(rows(&out, "runs"), before);
    // A different value is a different plan.
    let changed = write_spec(d.path(), "c.toml", &SPEC.replace("9.5", "9.0"));
    let o = run(&["run", changed.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn ctrl_c_saves_what_is_done_cleans_up_and_says_how_to_resume() {
    let d = tempfile::tempdir().unwrap();
    // 480 runs in parts of 4 on one thread: long enough to interrupt after the first parts.
    let spec = write_spec(d.path(), "long.toml", &SPEC.replace("40]", "480]"));
    let out = d.path().join("out");
    let child = bin()
        .args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while parts(&out, "runs").len() < 2 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let saved = parts(&out, "runs").len();
    assert!((2..120).contains(&saved), "{saved} parts saved: the interrupt did not stop the run part-way");
    assert!(err.contains(&format!("interrupted: {} runs saved", 4 * saved)) && err.contains("--resume"), "{err}");
    // Its private temporary directory is gone.
    let tmp: Vec<_> = std::fs::read_dir(out.join(".tmp")).map(|r| r.flatten().collect()).unwrap_or_default();
    assert!(tmp.is_empty(), "left behind: {:?}", tmp.iter().map(|e| e.path()).collect::<Vec<_>>());
    // Resume finishes it, equal to an uninterrupted run.
    assert!(run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--quiet"]).status.success());
    let reference = d.path().join("ref");
    assert!(run(&["run", spec.to_str().unwrap(), "--out", reference.to_str().unwrap(), "--quiet", "--threads", "1"]).status.success());
    assert_eq!(rows(&out, "runs"), rows(&reference, "runs"));
}

#[test]
fn resume_removes_the_temporary_directories_of_dead_processes_of_this_host() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "a.toml", SPEC);
    let out = d.path().join("out");
    assert!(run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).status.success());
    // A directory as a killed process of this host leaves it (pid 2^22 + 1 does not exist:
    // above the kernel's pid_max limit of 2^22).
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap().trim().replace(['/', ' '], "_");
    let stale = out.join(".tmp").join(format!("{host}-4194305-abc"));
    std::fs::create_dir_all(&stale).unwrap();
    // Its owner file names this host and the dead pid (what proves it dead, issue 28).
    std::fs::write(stale.join("owner"), format!("host={host} pid=4194305\n")).unwrap();
    // A directory with a dead-looking name but no owner file is not provably stale: kept.
    let unowned = out.join(".tmp").join(format!("{host}-4194306-abc"));
    std::fs::create_dir_all(&unowned).unwrap();
    let st = run(&["status", out.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&st.stdout).contains("stale temporary directories"), "{}", text(&st));
    assert!(run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--quiet"]).status.success());
    assert!(!stale.exists());
    assert!(unowned.exists());
}

#[test]
fn case_prints_one_number_format_in_si_or_engineering_units() {
    let table = |units: &str| {
        let o = run(&["case", "--H", "5", "--direction", "hoist", "--units", units]);
        assert!(o.status.success(), "{}", text(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    let value = |t: &str, key: &str| -> (f64, String) {
        let line = t.lines().find(|l| l.split_whitespace().next() == Some(key)).unwrap_or_else(|| panic!("no {key}"));
        let mut w = line.split_whitespace().skip(1);
        (w.next().unwrap().parse().unwrap(), w.next().unwrap_or("").to_string())
    };
    let (si, eng) = (table("si"), table("eng"));
    assert!(si.starts_with("terms: none (the paper model)"), "{si}");
    assert_eq!(value(&si, "bore"), (0.3, "m".into()));
    assert_eq!(value(&eng, "bore"), (300.0, "mm".into()));
    let (p_si, p_eng) = (value(&si, "p_lower_max"), value(&eng, "p_lower_max"));
    assert_eq!((p_si.1.as_str(), p_eng.1.as_str()), ("Pa", "MPa"));
    // 7 significant digits in both: the same number to 1e-6.
    assert!((p_si.0 * 1e-6 / p_eng.0 - 1.0).abs() < 1e-6, "{p_si:?} {p_eng:?}");
    assert_eq!(value(&eng, "f_d_lin").1, "Hz");
    assert_eq!(run(&["case", "--H", "5", "--direction", "hoist", "--units", "imperial"]).status.code(), Some(2));
}
