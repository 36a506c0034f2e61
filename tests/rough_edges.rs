//! The rough edges of issue 21, each with its test: unit slips refused with a hint, grid values
//! that differ only by rounding, a refused --resume naming the key, `plan` in spec syntax with
//! bands and criteria and a time-series-aware estimate, the `run` summary naming timeseries/.

mod common;

use common::{run, text, write_spec};

fn err(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn unit_slips_are_refused_with_a_hint() {
    for (set, needle) in [
        ("speed=2", "did you mean m/min or mm/s? (give m/s: 2 m/min = 0.0333 m/s"),
        ("p_back=10", "did you mean bar? (give pascals: 10 bar = 1e6 Pa"),
        ("bulk_modulus=1.27", "did you mean GPa? (give pascals: 1.27 GPa = 1.27e9 Pa)"),
    ] {
        let o = run(&["case", "--H", "5", "--direction", "hoist", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}: {}", text(&o));
        assert!(err(&o).contains(needle), "{set}: {}", err(&o));
    }
    // Plausible values pass: 0 gauge and 1 bar of back pressure, 2 m/min, 1.27 GPa.
    for set in ["p_back=0", "p_back=1e5", "speed=0.0333", "bulk_modulus=1.27e9"] {
        let o = run(&["case", "--H", "5", "--direction", "hoist", "--set", set, "--json"]);
        assert!(o.status.success(), "{set}: {}", text(&o));
    }
    // The slip is still possible on purpose.
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--set", "p_back=10", "--allow-implausible", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["case", "--H", "5", "--direction", "hoist", "--band", "3000:4500"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err(&o).contains("--band") && err(&o).contains("did you mean mHz? (give Hz: --band 3:4.5)"), "{}", err(&o));

    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), "mm.toml", "name = \"mm\"\n[[grid]]\nH = [5000]\ndirection = [\"hoist\"]\n");
    let o = run(&["plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err(&o).contains("mm.toml:3") && err(&o).contains("did you mean millimetres? (give metres: 5000 mm = 5 m)"), "{}", err(&o));
    let spec = write_spec(tmp.path(), "mhz.toml", "name = \"mhz\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[resonance]\nbands = [[3000.0, 4500.0]]\n");
    let o = run(&["plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err(&o).contains("mhz.toml:6: key `resonance.bands`") && err(&o).contains("did you mean mHz? (give Hz: [3000, 4500] mHz = [3, 4.5] Hz)"), "{}", err(&o));
    // A list over several lines: the error is at the implausible band's own line, not at `bands`.
    let spec = write_spec(tmp.path(), "mhz2.toml", "name = \"mhz2\"\n[[grid]]\nH = [5]\ndirection = [\"hoist\"]\n[resonance]\nbands = [\n  [1.0, 2.0],\n  [3000.0, 4500.0],\n]\n");
    let o = run(&["plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err(&o).contains("mhz2.toml:8: key `resonance.bands`") && err(&o).contains("[3000, 4500] Hz is outside"), "{}", err(&o));
}

#[test]
fn grid_values_that_differ_only_by_rounding_are_one_value() {
    // Two overlapping linspaces (0.4 m steps from 0 and from 0.4): 0.39999999999999997 and 0.4.
    let text = "name = \"r\"\n[[grid]]\nH = { linspace = [0, 9.6, 25] }\ndirection = [\"hoist\"]\n[[grid]]\nH = { linspace = [0.4, 10, 25] }\ndirection = [\"lower\"]\n";
    let raw: Vec<f64> = hydrosweep::study::values::linspace(0.0, 9.6, 25).into_iter().chain(hydrosweep::study::values::linspace(0.4, 10.0, 25)).collect();
    let mut distinct_raw = raw.clone();
    distinct_raw.sort_by(f64::total_cmp);
    distinct_raw.dedup();
    assert!(distinct_raw.len() > 26, "the generators themselves do differ by rounding: {}", distinct_raw.len());
    let spec = hydrosweep::study::Spec::parse(text, "r.toml").unwrap();
    let mut h: Vec<f64> = spec.grids.iter().flat_map(|g| g.axes[0].values.iter().map(|v| match v {
        hydrosweep::model::Value::Num(x) => *x,
        _ => unreachable!(),
    })).collect();
    // Each value is within a few ulps of the generator's, and the shortest decimal of its group.
    for (a, b) in h.iter().zip(&raw) {
        assert!((a - b).abs() <= 1e-12 * b.abs(), "{a} vs {b}");
    }
    h.sort_by(f64::total_cmp);
    h.dedup();
    assert_eq!(h.len(), 26, "0, 0.4, ..., 10: {h:?}");
    for (k, x) in h.iter().enumerate() {
        assert!((x - 0.4 * k as f64).abs() < 1e-12, "{x}");
    }
    assert!(h.contains(&0.4) && h.contains(&0.8) && h.contains(&8.8), "{h:?}");
    // Values farther apart than rounding stay as written.
    let spec = hydrosweep::study::Spec::parse("name = \"r\"\n[[grid]]\nH = [5.0, 5.000001]\ndirection = [\"hoist\"]\n", "r.toml").unwrap();
    assert_eq!(spec.grids[0].axes[0].values, vec![hydrosweep::model::Value::Num(5.0), hydrosweep::model::Value::Num(5.000001)]);
}

#[test]
fn plan_prints_spec_syntax_bands_criteria_and_an_estimate_with_time_series() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = run(&["plan", root.join("sweeps/sensitivity/sobol_hoist.toml").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("{ uniform = [0.5, 9.5] }") && out.contains("{ normal = [1.25e9, 5e7], truncate = [1e9, 1.5e9] }"), "{out}");
    assert!(!out.contains("Uniform {") && !out.contains("1000000000.0"), "{out}");
    let o = run(&["plan", root.join("sweeps/hoist_envelope.toml").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("resonance: bands = [[3, 4.5]] Hz"), "{out}");
    assert!(out.contains("criterion: x_amplitude = { max = 0.003 }") && out.contains("criterion: resonance_margin = { min = 0.0 }"), "{out}");
    assert!(out.contains("envelope: design = [\"bore\", \"rod\", \"p_back\"]; operating conditions: H, direction"), "{out}");
    assert!(out.contains("calibrated on 64 runs)"), "no time series, nothing written: {out}");
    let o = run(&["plan", root.join("sweeps/paper.toml").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("calibrated on 18 runs, time series sampled and written)"), "{out}");
}

#[test]
fn run_summary_and_refused_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let a = write_spec(tmp.path(), "a.toml", "name = \"a\"\n[base]\nt_end = 12\n[[grid]]\nH = [2.0, 5.0]\ndirection = [\"hoist\"]\n[output]\ntimeseries = true\nsample_dt = 0.01\n");
    let out = tmp.path().join("ds");
    let o = run(&["run", a.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let ts = out.join("timeseries");
    assert!(err(&o).contains(&format!("and {} (1 part file written in each)", ts.display())), "{}", err(&o));
    // The same grid with another t_end: nothing carries over, and the message names t_end.
    let b = write_spec(tmp.path(), "b.toml", &std::fs::read_to_string(&a).unwrap().replace("t_end = 12", "t_end = 15"));
    let o = run(&["run", b.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err(&o).contains("the key that differs: t_end (12 in the dataset, 15 in this spec)"), "{}", err(&o));
}

/// The per-run estimate of `plan` (ms) from its `estimate:` line.
fn per_run_ms(out: &str) -> f64 {
    let line = out.lines().find(|l| l.starts_with("estimate: ")).unwrap_or_else(|| panic!("no estimate line: {out}"));
    line["estimate: ".len()..].split(' ').next().unwrap().parse().unwrap_or_else(|_| panic!("{line}"))
}

#[test]
fn plan_estimate_counts_the_cost_of_writing_time_series() {
    // sweeps/paper.toml samples 15,001 points per run and writes them; the same runs without time
    // series cost a fraction of that. The estimate must see the difference (it said 11 min for 8 h 56 min).
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let paper = std::fs::read_to_string(root.join("sweeps/paper.toml")).unwrap();
    assert!(paper.contains("timeseries = true"));
    let tmp = tempfile::tempdir().unwrap();
    let bare = write_spec(tmp.path(), "bare.toml", &paper.replace("timeseries = true", "timeseries = false"));
    let o = run(&["plan", root.join("sweeps/paper.toml").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let with_ts = per_run_ms(&String::from_utf8_lossy(&o.stdout));
    let o = run(&["plan", bare.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let without = per_run_ms(&out);
    assert!(!out.contains("time series sampled and written"), "{out}");
    assert!(with_ts > 3.0 * without, "estimate with time series {with_ts} ms vs {without} ms without");
}

#[test]
fn readme_gives_the_first_build_time_as_a_range() {
    // The first build took 18 min on a loaded 2-core machine where the README said 9: a range, which covers that.
    let readme = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let at = readme.find("The first build takes ").expect("README states the first build time");
    let words: Vec<&str> = readme[at + "The first build takes ".len()..].split_whitespace().take(4).collect();
    assert_eq!((words[1], words[3]), ("to", "minutes"), "a range `A to B minutes`: {words:?}");
    let (lo, hi): (u32, u32) = (words[0].parse().unwrap(), words[2].parse().unwrap());
    assert!(lo < hi && lo <= 9 && hi >= 18, "{lo} to {hi} minutes");
}
