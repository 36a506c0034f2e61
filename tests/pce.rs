//! Sobol' indices from the sparse polynomial chaos expansion (`sensitivity::pce`): Ishigami
//! against its analytic indices, and the fit's own guarantees.

use hydrosweep::sensitivity::pce::{fit_pce, germ_coordinate, Germ, PceOptions};
use hydrosweep::sensitivity::SobolSequence;
use std::f64::consts::PI;

/// Analytic Ishigami indices (a = 7, b = 0.1): (S1, ST).
fn ishigami_truth() -> ([f64; 3], [f64; 3]) {
    let (a, b) = (7.0f64, 0.1f64);
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

fn ishigami(x: &[f64]) -> f64 {
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

/// n scrambled Sobol' points: germ coordinates (row-major) and outputs.
fn sample(n: u64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let seq = SobolSequence::new(3, seed).unwrap();
    let mut u = [0.0; 3];
    let (mut xi, mut y) = (Vec::new(), Vec::new());
    for i in 0..n {
        seq.point(i, &mut u);
        let x: Vec<f64> = u.iter().map(|&v| -PI + 2.0 * PI * v).collect();
        y.push(ishigami(&x));
        xi.extend(u.iter().map(|&v| germ_coordinate(Germ::Legendre, v)));
    }
    (xi, y)
}

#[test]
fn ishigami_n256_within_0_002_of_the_analytic_indices() {
    let (s1, st) = ishigami_truth();
    let mut worst: f64 = 0.0;
    for seed in [1, 2, 3, 7, 11] {
        let (xi, y) = sample(256, seed);
        let fit = fit_pce("y", &xi, &[Germ::Legendre; 3], &y, &PceOptions::default()).unwrap();
        let s = fit.indices();
        for i in 0..3 {
            let e = (s.s1[i] - s1[i]).abs().max((s.st[i] - st[i]).abs());
            worst = worst.max(e);
            assert!(e < 0.002, "seed {seed} factor {i}: S1 {} ST {} (degree {}, {} terms, LOO {:.2e})", s.s1[i], s.st[i], fit.degree, fit.terms.len(), fit.loo_error);
        }
        assert!(fit.loo_error < 1e-3, "{}", fit.loo_error);
        eprintln!("seed {seed}: degree {} terms {} LOO {:.2e}", fit.degree, fit.terms.len(), fit.loo_error);
    }
    eprintln!("worst |error| over 5 seeds: {worst:.2e}");
}

mod common;

use common::{run, text, write_spec};
use serde_json::Value;

fn analyze_json(dir: &std::path::Path, extra: &[&str]) -> Value {
    let mut args = vec!["analyze", dir.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "analyze: {}", text(&o));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

fn rows<'a>(v: &'a Value, method: &str) -> Vec<&'a Value> {
    v["pce"]
        .as_array()
        .into_iter()
        .flatten()
        .chain(v["outputs"].as_array().into_iter().flatten())
        .flat_map(|o| o["indices"].as_array().unwrap().iter())
        .filter(|r| r["method"] == method)
        .collect()
}

fn find<'a>(rows: &[&'a Value], output: &str, index: &str, factor: &str) -> &'a Value {
    rows.iter().find(|r| r["output"] == output && r["index"] == index && r["factor"] == factor && r["factor2"].is_null()).unwrap_or_else(|| panic!("{output} {index} {factor}"))
}

/// `method = "pce"`, n = 256, through plan → run → analyze: every S1 and ST within 0.002 of
/// the analytic values, written to indices.parquet with method = "pce", and the fit reported.
#[test]
fn ishigami_pce_dataset_through_the_binary() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "ish.toml",
        r#"
name = "ish-pce"
model = "ishigami"
[sensitivity]
method = "pce"
n = 256
seed = 5
[factors]
x1 = { uniform = [-3.141592653589793, 3.141592653589793] }
x2 = { uniform = [-3.141592653589793, 3.141592653589793] }
x3 = { uniform = [-3.141592653589793, 3.141592653589793] }
"#,
    );
    let plan = run(&["plan", spec.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&plan.stdout).contains("runs: 256 (sensitivity: pce, n = 256"), "{}", text(&plan));
    let out = tmp.path().join("ish");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let v = analyze_json(&out, &[]);
    assert_eq!(v["method"], "pce");
    let (s1, st) = ishigami_truth();
    let r = rows(&v, "pce");
    assert_eq!(r.len(), 3 + 3 + 3);
    for (i, f) in ["x1", "x2", "x3"].iter().enumerate() {
        let a = find(&r, "y", "S1", f)["value"].as_f64().unwrap();
        let b = find(&r, "y", "ST", f)["value"].as_f64().unwrap();
        assert!((a - s1[i]).abs() < 0.002 && (b - st[i]).abs() < 0.002, "{f}: S1 {a} ST {b}");
    }
    let fit = &v["pce"][0];
    assert!(fit["degree"].as_u64().unwrap() >= 8 && fit["loo_error"].as_f64().unwrap() < 1e-3, "{fit}");
    for f in ["indices.parquet", "pce.parquet", "pce_terms.parquet", "distribution.parquet"] {
        assert!(out.join("sensitivity").join(f).exists(), "{f}");
    }
    let idx = common::rows_of_file(&out.join("sensitivity").join("indices.parquet"));
    assert!(idx.iter().all(|row| row[1] == "pce"), "every row is a PCE index");
    let terms = common::rows_of_file(&out.join("sensitivity").join("pce_terms.parquet"));
    assert_eq!(terms.len() as u64, fit["terms"].as_u64().unwrap());
}

/// The cylinder's f_d_lin (a smooth output): `analyze --pce` on a Saltelli dataset gives indices
/// inside the Saltelli estimates' bootstrap intervals.
#[test]
fn cylinder_f_d_lin_pce_agrees_with_saltelli() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "cyl.toml",
        r#"
name = "cyl-pce-check"
[base]
direction = "hoist"
t_end = 6.0
[sensitivity]
method = "sobol"
n = 256
second_order = false
seed = 11
[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.25, 0.35] }
rod = { uniform = [0.14, 0.22] }
bulk_modulus = { normal = [1.25e9, 5e7] }
"#,
    );
    let out = tmp.path().join("cyl");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let v = analyze_json(&out, &["--pce", "--outputs", "f_d_lin"]);
    let sal = rows(&v, "sobol");
    let pce = rows(&v, "pce");
    assert_eq!(v["pce"][0]["germs"], serde_json::json!(["legendre", "legendre", "legendre", "hermite"]));
    for f in ["H", "bore", "rod", "bulk_modulus"] {
        for idx in ["S1", "ST"] {
            let s = find(&sal, "f_d_lin", idx, f);
            let p = find(&pce, "f_d_lin", idx, f)["value"].as_f64().unwrap();
            let (lo, hi) = (s["conf_low"].as_f64().unwrap(), s["conf_high"].as_f64().unwrap());
            eprintln!("{idx} {f}: pce {p:.5} saltelli {:.5} [{lo:.5}, {hi:.5}]", s["value"]);
            assert!(lo <= p && p <= hi, "{idx} {f}: PCE {p} outside the Saltelli interval [{lo}, {hi}]");
        }
    }
    assert!(v["pce"][0]["loo_error"].as_f64().unwrap() < 1e-2, "{}", v["pce"][0]);
}

/// Bad PCE specs: n missing, a Saltelli-only key, n out of range (exit 2, naming the key).
#[test]
fn pce_spec_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let head = "name = \"p\"\nmodel = \"ishigami\"\n[sensitivity]\nmethod = \"pce\"\n";
    let factors = "[factors]\nx1 = { uniform = [0, 1] }\nx2 = { uniform = [0, 1] }\nx3 = { uniform = [0, 1] }\n";
    for (body, want) in [
        ("seed = 1\n", "sensitivity.n"),
        ("n = 64\nsecond_order = true\n", "second_order"),
        ("n = 4\n", "[8, 1073741824]"),
        ("n = 64\nreplicates = 3\n", "sensitivity.replicates"),
        ("n = 64\nreplicates = 128\n", "a power of 2 from 1 to n = 64"),
    ] {
        let spec = write_spec(tmp.path(), "p.toml", &format!("{head}{body}{factors}"));
        let o = run(&["plan", spec.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        assert!(text(&o).contains(want), "{body}: {}", text(&o));
    }
}

/// Issue 30, item 3: a PCE whose fit keeps only the constant term on a varying output (n = 8
/// points: x_amplitude over H and bore, seed 1) explains none of its variance: S1 and ST are
/// NaN, not 0, and the warning says why.
#[test]
fn a_constant_only_fit_of_a_varying_output_has_nan_indices() {
    let d = tempfile::tempdir().unwrap();
    let spec = d.path().join("p.toml");
    std::fs::write(
        &spec,
        "name = \"p\"\n[base]\ndirection = \"hoist\"\n[sensitivity]\nmethod = \"pce\"\nn = 8\nseed = 1\n[factors]\n\
         H = { uniform = [0.5, 9.5] }\nbore = { uniform = [0.26, 0.34] }\n",
    )
    .unwrap();
    let out = d.path().join("P");
    let bin = env!("CARGO_BIN_EXE_hydrosweep");
    let o = std::process::Command::new(bin).args(["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = std::process::Command::new(bin).args(["analyze", out.to_str().unwrap(), "--outputs", "x_amplitude"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (text, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(err.contains("kept only the constant term") && err.contains("NaN"), "{err}");
    assert!(text.contains("1 of 3 terms"), "{text}");
    for f in ["H", "bore"] {
        let line = text.lines().find(|l| l.split_whitespace().next() == Some(f)).unwrap_or_else(|| panic!("no row {f}: {text}"));
        assert_eq!(line.split_whitespace().skip(1).collect::<Vec<_>>(), ["NaN", "NaN"], "{line}");
    }
}
