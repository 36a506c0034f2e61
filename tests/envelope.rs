//! `hydrosweep envelope` through the binary: run a grid → envelope → compare with the runs.

mod common;

use common::{col, parts, rows, run, text, write_spec};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const GRID: &str = r#"
name = "env"
[[grid]]
bore = [0.3, 0.35]
rod = [0.16, 0.2]
H = [1.0, 5.0, 9.0]
direction = ["hoist", "lower"]

[resonance]
bands = [[3.0, 4.5]]
"#;

const CRITERIA: &str = r#"
[criteria]
resonance_margin = { min = 0.0 }
x_amplitude = { max = 3e-3 }
p_upper_min = { min = -1e5 }
f_d_lin = { min = 2.0, max = 9.0 }

[envelope]
design = ["bore", "rod"]
"#;

fn run_spec(dir: &Path, name: &str, body: &str) -> PathBuf {
    let spec = write_spec(dir, &format!("{name}.toml"), body);
    let out = dir.join(name);
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "run {name}: {}", text(&o));
    out
}

fn envelope_json(dir: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["envelope", dir.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "envelope: {}", text(&o));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

/// serde_json parses floats to within 1 ulp (no `float_roundtrip`): equal up to that.
fn same(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 2.0 * f64::EPSILON * a.abs().max(b.abs())
}

fn bits(s: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(s, 16).unwrap())
}

/// One run as read back from the runs table: id, bore, rod, H, direction, and the columns.
struct RunRow {
    id: u64,
    design: (f64, f64),
    h: f64,
    direction: String,
    ok: bool,
    v: BTreeMap<&'static str, f64>,
}

fn runs(dir: &Path) -> Vec<RunRow> {
    let n = hydrosweep::dataset::columns().len();
    rows(dir, "runs")
        .iter()
        .map(|r| {
            let mut v = BTreeMap::new();
            for c in ["x_amplitude", "p_lower_min", "p_upper_min", "f_d_lin"] {
                v.insert(c, bits(&r[col(c)]));
            }
            v.insert("resonance_margin", bits(&r[n]));
            RunRow {
                id: r[col("run_id")].parse().unwrap(),
                design: (bits(&r[col("bore")]), bits(&r[col("rod")])),
                h: bits(&r[col("H")]),
                direction: r[col("direction")].clone(),
                ok: r[col("status")] == "ok",
                v,
            }
        })
        .collect()
}

/// A float column of `DIR/envelope/envelope.parquet`, exactly.
fn envelope_column(dir: &Path, name: &str) -> Vec<f64> {
    use arrow::array::AsArray;
    let f = std::fs::File::open(dir.join("envelope/envelope.parquet")).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap();
    let mut v = Vec::new();
    for b in reader {
        let b = b.unwrap();
        v.extend(b.column_by_name(name).unwrap().as_primitive::<arrow::datatypes::Float64Type>().values().iter().copied());
    }
    v
}

fn design_of(env: &Value, bore: f64, rod: f64) -> &Value {
    env["designs"].as_array().unwrap().iter().find(|d| d["bore"].as_f64() == Some(bore) && d["rod"].as_f64() == Some(rod)).unwrap()
}

#[test]
fn envelope_equals_an_independent_group_by_with_and_without_criteria() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "env", &format!("{GRID}{CRITERIA}"));
    let all = runs(&ds);
    assert_eq!(all.len(), 24);
    let env = envelope_json(&ds, &[]);
    assert_eq!(env["design_keys"], serde_json::json!(["bore", "rod"]));
    assert_eq!(env["operating_keys"], serde_json::json!(["H", "direction"]));
    assert_eq!(env["designs"].as_array().unwrap().len(), 4);
    let crit: [(&str, Option<f64>, Option<f64>); 4] =
        [("resonance_margin", Some(0.0), None), ("x_amplitude", None, Some(3e-3)), ("p_upper_min", Some(-1e5), None), ("f_d_lin", Some(2.0), Some(9.0))];
    for (bore, rod) in [(0.3, 0.16), (0.3, 0.2), (0.35, 0.16), (0.35, 0.2)] {
        let d = design_of(&env, bore, rod);
        let members: Vec<&RunRow> = all.iter().filter(|r| r.design == (bore, rod)).collect();
        assert_eq!(d["n_conditions"], 6);
        assert_eq!(d["n_failed"].as_u64().unwrap(), members.iter().filter(|r| !r.ok).count() as u64);
        let mut feasible = members.iter().all(|r| r.ok);
        for (c, lo, hi) in crit {
            // The reference: the least margin over the runs, the first run_id on a tie.
            let margin = |x: f64| lo.map(|l| x - l).unwrap_or(f64::INFINITY).min(hi.map(|h| h - x).unwrap_or(f64::INFINITY));
            let worst = members.iter().filter(|r| r.ok).fold(None::<&&RunRow>, |b, r| match b {
                Some(b) if margin(r.v[c]) >= margin(b.v[c]) => Some(b),
                _ => Some(r),
            });
            let w = worst.unwrap();
            assert!(same(d[format!("worst_{c}")].as_f64().unwrap(), w.v[c]), "{c} of ({bore}, {rod})");
            assert_eq!(d[format!("worst_{c}_run_id")].as_u64().unwrap(), w.id);
            assert!(same(d[format!("worst_{c}_H")].as_f64().unwrap(), w.h));
            assert_eq!(d[format!("worst_{c}_direction")].as_str().unwrap(), w.direction);
            assert!(same(d[format!("margin_{c}")].as_f64().unwrap(), margin(w.v[c])));
            let pass = members.iter().all(|r| !r.ok || margin(r.v[c]) >= 0.0);
            assert_eq!(d[format!("pass_{c}")].as_bool().unwrap(), pass, "{c} of ({bore}, {rod})");
            feasible &= pass;
        }
        assert_eq!(d["feasible"].as_bool().unwrap(), feasible);
    }
    // Without criteria: the largest swing, the lowest pressures, the smallest margin.
    let bare = run_spec(tmp.path(), "bare", GRID);
    let env = envelope_json(&bare, &["--design", "bore,rod"]);
    assert!(env["criteria"].as_array().unwrap().is_empty());
    let all = runs(&bare);
    for (bore, rod) in [(0.3, 0.16), (0.35, 0.2)] {
        let d = design_of(&env, bore, rod);
        let m: Vec<&RunRow> = all.iter().filter(|r| r.design == (bore, rod) && r.ok).collect();
        let max = |c: &str| m.iter().map(|r| r.v[c]).fold(f64::NEG_INFINITY, f64::max);
        let min = |c: &str| m.iter().map(|r| r.v[c]).fold(f64::INFINITY, f64::min);
        assert!(same(d["worst_x_amplitude"].as_f64().unwrap(), max("x_amplitude")));
        assert!(same(d["worst_p_lower_min"].as_f64().unwrap(), min("p_lower_min")));
        assert!(same(d["worst_p_upper_min"].as_f64().unwrap(), min("p_upper_min")));
        assert!(same(d["worst_resonance_margin"].as_f64().unwrap(), min("resonance_margin")));
        assert!(d.get("pass_x_amplitude").is_none() && d.get("binding").is_none());
    }
    let envelope_file = bare.join("envelope").join("envelope.parquet");
    assert!(envelope_file.is_file());
    assert_eq!(common::rows_of_file(&envelope_file).len(), 4);
}

#[test]
fn feasible_on_the_edge_of_a_criterion_is_inclusive() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "edge", &format!("{GRID}[envelope]\ndesign = [\"bore\", \"rod\"]\n"));
    let env = envelope_json(&ds, &[]);
    assert_eq!(design_of(&env, 0.35, 0.2)["feasible"], true, "no criteria: no run failed");
    // The exact value from the file (the designs sorted by bore, then rod: (0.35, 0.2) is last).
    let w = *envelope_column(&ds, "worst_x_amplitude").last().unwrap();
    assert_eq!(envelope_column(&ds, "bore"), vec![0.3, 0.3, 0.35, 0.35]);
    assert_eq!(envelope_column(&ds, "rod"), vec![0.16, 0.2, 0.16, 0.2]);
    // The limit exactly on the design's largest swing passes; the next float below fails.
    for (limit, feasible) in [(w, true), (f64::from_bits(w.to_bits() - 1), false)] {
        let spec = write_spec(tmp.path(), "edge2.toml", &format!("{GRID}[criteria]\nx_amplitude = {{ max = {limit:?} }}\n[envelope]\ndesign = [\"bore\", \"rod\"]\n"));
        let e = envelope_json(&ds, &["--spec", spec.to_str().unwrap()]);
        let d = design_of(&e, 0.35, 0.2);
        assert_eq!(d["feasible"].as_bool(), Some(feasible), "limit {limit:?} on worst {w:?}");
        assert!(same(d["margin_x_amplitude"].as_f64().unwrap(), limit - w));
        assert_eq!(d["binding"], "x_amplitude");
    }
}

#[test]
fn bad_envelopes_are_refused_with_file_line_key_and_exit_codes() {
    let tmp = tempfile::tempdir().unwrap();
    // A design key that does not vary: exit 2 at its line.
    let spec = write_spec(tmp.path(), "bad.toml", &format!("{GRID}[envelope]\ndesign = [\"bore\", \"mass\"]\n"));
    let o = run(&["plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:12") && err.contains("key `envelope.design`") && err.contains("`mass` does not vary") && err.contains("allowed: bore, rod, H, direction"), "{err}");
    let spec = write_spec(tmp.path(), "bad2.toml", &format!("{GRID}[envelope]\ndesign = [\"bor\"]\n"));
    let o = run(&["plan", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("bore"), "{}", text(&o));

    let ds = run_spec(tmp.path(), "plain", GRID);
    // No design keys anywhere: exit 2 with the way out.
    let o = run(&["envelope", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--design"), "{}", text(&o));
    let o = run(&["envelope", ds.to_str().unwrap(), "--design", "bore,k_l"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`k_l` is not a varying key"), "{}", text(&o));
    // --spec of another plan: exit 2.
    let other = write_spec(tmp.path(), "other.toml", &GRID.replace("9.0]", "9.5]"));
    let o = run(&["envelope", ds.to_str().unwrap(), "--design", "bore", "--spec", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("plans other runs"), "{}", text(&o));

    // A damaged part: exit 1 naming it, and nothing written.
    let part = parts(&ds, "runs").pop().unwrap();
    let bytes = std::fs::read(&part).unwrap();
    std::fs::write(&part, &bytes[..bytes.len() / 2]).unwrap();
    let o = run(&["envelope", ds.to_str().unwrap(), "--design", "bore"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains(part.file_name().unwrap().to_str().unwrap()), "{}", text(&o));
    assert!(!ds.join("envelope").join("envelope.parquet").exists());
    // A missing part: incomplete, exit 3.
    std::fs::remove_file(&part).unwrap();
    let o = run(&["envelope", ds.to_str().unwrap(), "--design", "bore"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("incomplete: 24 of 24 planned runs are missing"), "{}", text(&o));
}

/// The worked example of README.md: its commands give its answer.
#[test]
fn the_worked_example_of_the_readme() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/hoist_envelope.toml");
    let out = tmp.path().join("he");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["envelope", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let answer = String::from_utf8_lossy(&o.stdout);
    assert!(answer.contains("165 designs over bore x rod x p_back (34 operating conditions each over H, direction)"), "{answer}");
    assert!(answer.contains("feasible designs: 2 of 165"), "{answer}");
    assert!(answer.contains("bore = 0.34, rod = 0.14, p_back = 3000000: least margin resonance_margin = 0.019643"), "{answer}");
    assert!(answer.contains("bore = 0.35, rod = 0.14, p_back = 3000000: least margin resonance_margin = 0.050217"), "{answer}");
    assert!(answer.contains("bore = 0.33, rod = 0.14, p_back = 3000000: resonance_margin = -0.01306"), "{answer}");
    let env = envelope_json(&out, &[]);
    assert_eq!(env["feasible"], serde_json::json!([{"bore": 0.34, "rod": 0.14, "p_back": 3e6}, {"bore": 0.35, "rod": 0.14, "p_back": 3e6}]));
}
