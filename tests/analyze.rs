//! `hydrosweep analyze` through the binary: plan → run → Parquet → analyze.

mod common;

use common::{run, text, write_spec};
use parquet::file::reader::{FileReader, SerializedFileReader};
use serde_json::Value;
use std::path::Path;

fn run_spec(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let spec = write_spec(dir, &format!("{name}.toml"), body);
    let out = dir.join(name);
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "run {name}: {}", text(&o));
    out
}

fn analyze_json(dir: &Path, extra: &[&str]) -> (Value, String) {
    let mut args = vec!["analyze", dir.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "analyze: {}", text(&o));
    (serde_json::from_slice(&o.stdout).expect("JSON on stdout"), String::from_utf8_lossy(&o.stderr).into())
}

/// The index row (output, index, factor[, factor2]) of an analyze JSON report.
fn index<'a>(v: &'a Value, output: &str, idx: &str, factor: &str, factor2: Option<&str>) -> &'a Value {
    let out = v["outputs"].as_array().unwrap().iter().find(|o| o["output"] == output).unwrap_or_else(|| panic!("no output {output}"));
    out["indices"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["index"] == idx && r["factor"] == factor && r["factor2"].as_str() == factor2)
        .unwrap_or_else(|| panic!("no {idx} {factor} {factor2:?} for {output}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn parquet_rows_and_meta(p: &Path) -> (i64, Vec<(String, String)>) {
    let r = SerializedFileReader::new(std::fs::File::open(p).unwrap()).unwrap();
    let md = r.metadata().file_metadata();
    let kv = md.key_value_metadata().cloned().unwrap_or_default();
    (md.num_rows(), kv.into_iter().map(|k| (k.key, k.value.unwrap_or_default())).collect())
}

const ISHIGAMI: &str = r#"
name = "ishigami-check"
model = "ishigami"

[sensitivity]
method = "sobol"
n = 16384
second_order = true
seed = 7

[factors]
x1 = { uniform = [-3.141592653589793, 3.141592653589793] }
x2 = { uniform = [-3.141592653589793, 3.141592653589793] }
x3 = { uniform = [-3.141592653589793, 3.141592653589793] }
"#;

#[test]
fn ishigami_through_the_whole_pipeline() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "ishigami", ISHIGAMI);
    // Seed 3 and 100 resamples: the bootstrap of tests/sensitivity.rs on the same rows.
    let (v, _) = analyze_json(&ds, &["--seed", "3", "--resamples", "100"]);
    assert_eq!(v["model"], "ishigami");
    assert_eq!(v["method"], "sobol");
    assert_eq!(v["runs"], 16384 * 8);
    let s1 = [0.3139, 0.4424, 0.0];
    let st = [0.5576, 0.4424, 0.2437];
    for (i, x) in ["x1", "x2", "x3"].iter().enumerate() {
        for (idx, want) in [("S1", s1[i]), ("ST", st[i])] {
            let r = index(&v, "y", idx, x, None);
            let (val, conf, lo, hi) = (f(&r["value"]), f(&r["conf"]), f(&r["conf_low"]), f(&r["conf_high"]));
            eprintln!("{idx}[{x}] = {val:.4} ± {conf:.4} [{lo:.4}, {hi:.4}] (analytic {want})");
            assert!((val - want).abs() < 0.01, "{idx}[{x}] = {val} vs {want}");
            assert!((val - want).abs() <= conf + 1e-4 && lo <= want + 1e-4 && want - 1e-4 <= hi, "{idx}[{x}] CI {r}");
            assert_eq!(r["n_used"], 16384);
        }
    }
    let r = index(&v, "y", "S2", "x1", Some("x3"));
    let (val, conf) = (f(&r["value"]), f(&r["conf"]));
    assert!((val - 0.2437).abs() < 0.02 && (val - 0.2437).abs() <= conf, "S13 {r}");

    // The files: long format, 3 S1 + 3 ST + 3 S2 rows; convergence at N/8, N/4, N/2, N; the
    // dataset's provenance on both.
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(ds.join("hydrosweep.json")).unwrap()).unwrap();
    for (file, rows) in [("indices.parquet", 9), ("convergence.parquet", 36)] {
        let (n, kv) = parquet_rows_and_meta(&ds.join("sensitivity").join(file));
        assert_eq!(n, rows, "{file}");
        let get = |k: &str| kv.iter().find(|(key, _)| key == k).map(|(_, v)| v.clone());
        assert_eq!(get("hydrosweep.spec_sha256").as_deref(), manifest["spec_sha256"].as_str(), "{file}");
        assert_eq!(get("hydrosweep.spec_toml").as_deref(), manifest["spec_toml"].as_str(), "{file}");
        assert!(get("hydrosweep.version").is_some() && get("hydrosweep.analyze").unwrap().contains("\"seed\":3"));
    }
    // Deterministic for a seed, whatever the number of threads.
    let o = common::bin()
        .args(["analyze", ds.to_str().unwrap(), "--json", "--seed", "3", "--resamples", "100"])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    let v1: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v1["outputs"], v["outputs"]);
    // The readable table ranks by ST.
    let o = run(&["analyze", ds.to_str().unwrap(), "--resamples", "20"]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", text(&o));
    let pos = |x: &str| t.find(&format!("\n{x} ")).unwrap_or_else(|| panic!("{x} in\n{t}"));
    assert!(pos("x1") < pos("x2") && pos("x2") < pos("x3"), "{t}");
    assert!(t.contains("S2, largest first") && t.contains("x1 × x3"), "{t}");
}

/// A cylinder Sobol' study where some runs fail (the step limit is low for the stiffest
/// designs), in parts of 64 runs.
const CYLINDER_FAILING: &str = concat!(
    sobol_cylinder_64!("cylinder-failing"),
    r#"
[solver]
# DOP853, whose step counts the max-steps guard below was set against (some runs fail).
method = "dop853"
max_steps = MAX_STEPS

[output]
chunk_runs = 64
"#
);

#[test]
fn cylinder_with_failed_runs_reports_dropped_points() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "cyl", &CYLINDER_FAILING.replace("MAX_STEPS", "560"));
    let (v, stderr) = analyze_json(&ds, &["--resamples", "50"]);
    let failed = v["failed_runs"].as_u64().unwrap();
    assert!(failed > 0 && failed < 384, "failed runs: {failed}");
    let out = v["outputs"].as_array().unwrap();
    let x_stop = out.iter().find(|o| o["output"] == "x_stop").unwrap();
    let (n, used) = (x_stop["n"].as_u64().unwrap(), x_stop["n_used"].as_u64().unwrap());
    assert!(n == 64 && used < 64 && used > 0, "{x_stop}");
    assert!(
        stderr.lines().any(|l| l.starts_with("warning: output") && l.contains("x_stop") && l.contains("dropped for failed or NaN runs")),
        "{stderr}"
    );
    // t_settle never settles here (ζ ≈ 1e-4): a default output with nothing left is skipped
    // with a warning; named explicitly it is an error (exit 1) after the others are written.
    assert!(stderr.contains("warning: output `t_settle` skipped"), "{stderr}");
    assert!(v["failed"].as_array().unwrap().iter().any(|x| x["output"] == "t_settle"));
    let o = run(&["analyze", ds.to_str().unwrap(), "--resamples", "10", "--outputs", "x_stop,t_settle"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`t_settle`") && String::from_utf8_lossy(&o.stdout).contains("== x_stop"), "{}", text(&o));
    // Every default output that has data is there; no input columns.
    for o in ["k_hyd", "f_n_lin", "x_stop", "p_lower_max", "v_max"] {
        assert!(out.iter().any(|x| x["output"] == o), "{o}");
    }
    assert!(!out.iter().any(|x| x["output"] == "H" || x["output"] == "area_lower"));
    let st = f(&index(&v, "x_stop", "ST", "H", None)["value"]);
    assert!(st.is_finite(), "{st}");

    // Named outputs only; bad flags exit 2 naming the flag.
    let (v2, _) = analyze_json(&ds, &["--resamples", "10", "--outputs", "x_stop,k_hyd"]);
    assert_eq!(v2["outputs"].as_array().unwrap().len(), 2);
    for (args, flag) in [
        (vec!["--outputs", "x_stpo"], "--outputs"),
        (vec!["--outputs", "status"], "--outputs"),
        (vec!["--conf", "1.5"], "--conf"),
        (vec!["--resamples", "many"], "--resamples"),
    ] {
        let mut a = vec!["analyze", ds.to_str().unwrap()];
        a.extend(args);
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {}", text(&o));
        assert!(String::from_utf8_lossy(&o.stderr).contains(flag), "{a:?}: {}", text(&o));
    }
    let o = run(&["analyze", ds.to_str().unwrap(), "--outputs", "x_stpo"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("did you mean `x_stop`"), "{}", text(&o));

    // A missing part: incomplete, naming the runs and `hydrosweep status`.
    std::fs::remove_file(ds.join("runs").join("part-000000002.parquet")).unwrap();
    let o = run(&["analyze", ds.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(err.contains("incomplete") && err.contains("128..=191") && err.contains("hydrosweep status"), "{err}");
}

#[test]
fn grid_dataset_is_not_a_sensitivity_study() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "grid", "name = \"g\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = [1.0, 2.0]\n");
    let o = run(&["analyze", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a sensitivity dataset"), "{}", text(&o));
    let o = run(&["analyze", tmp.path().join("nowhere").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not a directory"), "{}", text(&o));
}

const LOCAL: &str = r#"
name = "local-h5-hoist"

[base]
H = 5.0
direction = "hoist"
bore = 0.3
rod = 0.2
k_delta = 2e4
bulk_modulus = 1.25e9
dead_length = 0.05
mass = 50010.0
t_end = 10.0

[sensitivity]
method = "local"
factors = ["H", "bore", "rod", "k_delta", "bulk_modulus", "dead_length", "mass"]
"#;

#[test]
fn local_exact_derivative_agrees_with_differences() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "local", LOCAL);
    let (v, _) = analyze_json(&ds, &[]);
    assert_eq!(v["method"], "local");
    let factors: Vec<String> = v["factors"].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect();
    assert_eq!(factors.len(), 7);
    for o in ["k_hyd", "f_n_lin", "f_d_lin", "zeta_lin"] {
        for fac in &factors {
            let fd = f(&index(&v, o, "elasticity", fac, None)["value"]);
            let ex = f(&index(&v, o, "derivative", fac, None)["value"]);
            eprintln!("{o:>9} / {fac:<13} differences {fd:>+.8}  exact {ex:>+.8}");
            assert!((fd - ex).abs() < 1e-5 * (1.0 + ex.abs()), "{o} w.r.t. {fac}: {fd} vs {ex}");
        }
    }
    // Closed-form checks: k ∝ E, ω_n ∝ m^(-1/2), ζ ∝ k_δ.
    assert!((f(&index(&v, "k_hyd", "derivative", "bulk_modulus", None)["value"]) - 1.0).abs() < 1e-12);
    assert!((f(&index(&v, "f_n_lin", "derivative", "mass", None)["value"]) + 0.5).abs() < 1e-12);
    assert!((f(&index(&v, "zeta_lin", "derivative", "k_delta", None)["value"]) - 1.0).abs() < 1e-12);
    // Measured outputs get elasticities but no exact derivative.
    let x = v["outputs"].as_array().unwrap().iter().find(|o| o["output"] == "x_stop").unwrap();
    assert!(x["indices"].as_array().unwrap().iter().all(|r| r["index"] == "elasticity"));
    assert!(ds.join("sensitivity/indices.parquet").is_file() && !ds.join("sensitivity/convergence.parquet").exists());
}

#[test]
fn sensitivity_sweeps_are_valid_plans() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/sensitivity");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let plan = hydrosweep::study::Plan::from_file(&p, false).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let sa = plan.sensitivity().unwrap_or_else(|| panic!("{}: not a sensitivity study", p.display()));
            assert!(!sa.factor_names().is_empty());
            n += 1;
        }
    }
    assert_eq!(n, 5);
}

const FAILURE_CASE: &str = r#"
name = "failure-case"

[base]
direction = "hoist"

[solver]
max_steps = 124

[sensitivity]
method = "sobol"
n = 512
second_order = false
seed = 3

[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.26, 0.34] }
t_end = { uniform = [8.0, 9.5] }
"#;

/// Issue 20, defect 2: failed transients (max_steps = 124) no longer cost the linear outputs
/// their base points: S1 of k_hyd (and f_d_lin) is that of the failure-free study, within its
/// interval, while the measured outputs that are NaN drop their base points with a warning
/// that says dropping can bias.
#[test]
fn failed_runs_do_not_bias_outputs_that_exist() {
    let tmp = tempfile::tempdir().unwrap();
    let fail = run_spec(tmp.path(), "fail", FAILURE_CASE);
    let ok = run_spec(tmp.path(), "ok", &FAILURE_CASE.replace("max_steps = 124", ""));
    let outs = ["--outputs", "k_hyd,f_d_lin,x_amplitude"];
    let (vf, errf) = analyze_json(&fail, &outs);
    let (vo, _) = analyze_json(&ok, &outs);
    assert!(f(&vf["failed_runs"]) > 100.0, "the failure case fails runs: {}", vf["failed_runs"]);
    assert_eq!(vo["failed_runs"], 0);
    for out in ["k_hyd", "f_d_lin"] {
        let o = vf["outputs"].as_array().unwrap().iter().find(|o| o["output"] == out).unwrap();
        assert_eq!(o["n_used"], 512, "{out} keeps every base point");
        for fac in ["H", "bore", "t_end"] {
            let (a, b) = (index(&vf, out, "S1", fac, None), index(&vo, out, "S1", fac, None));
            let (lo, hi) = (f(&b["conf_low"]), f(&b["conf_high"]));
            assert!(lo <= f(&a["value"]) && f(&a["value"]) <= hi, "{out} S1 {fac}: {} outside [{lo}, {hi}]", a["value"]);
            // The linear columns do not depend on the transient: the same rows, the same numbers.
            assert_eq!(a["value"], b["value"], "{out} S1 {fac}");
        }
    }
    let xa = vf["outputs"].as_array().unwrap().iter().find(|o| o["output"] == "x_amplitude").unwrap();
    assert!(f(&xa["n_used"]) < 500.0, "x_amplitude is NaN where the transient failed");
    assert!(errf.contains("x_amplitude") && errf.contains("biase"), "warning: {errf}");
    assert!(!errf.contains("`k_hyd`") && !errf.contains("k_hyd,"), "no drop warning for k_hyd: {errf}");
}

const SMALL_CYL: &str = r#"
name = "small-cyl"

[base]
direction = "hoist"
t_end = 8.0

[sensitivity]
method = "sobol"
n = 16
second_order = false
seed = 5

[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.26, 0.34] }

[resonance]
bands = [[3.0, 4.5], [11.0, 13.0]]
"#;

fn outputs_of(p: &Path) -> (Vec<String>, Vec<String>) {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).unwrap()).unwrap();
    let kv = b.metadata().file_metadata().key_value_metadata().cloned().unwrap_or_default();
    let constant: Vec<String> =
        kv.iter().find(|k| k.key == "hydrosweep.constant_outputs").and_then(|k| serde_json::from_str(k.value.as_deref().unwrap()).ok()).unwrap();
    let mut outs = Vec::new();
    for batch in b.build().unwrap() {
        let batch = batch.unwrap();
        let c = arrow::compute::cast(batch.column_by_name("output").unwrap(), &arrow::datatypes::DataType::Utf8).unwrap();
        use arrow::array::AsArray;
        for s in c.as_string::<i32>().iter().flatten() {
            if !outs.iter().any(|o: &String| o == s) {
                outs.push(s.to_string());
            }
        }
    }
    (outs, constant)
}

/// Issue 20, defect 6: resonance_margin is a default output; constant outputs (eig3_*) are
/// reported as constant, not ranked, and listed in the file's metadata; `--outputs x` merges
/// into an earlier indices.parquet of the same dataset and options, and replaces (with a
/// warning) one made with other options.
#[test]
fn outputs_merge_constants_and_resonance_margin() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = run_spec(tmp.path(), "small", SMALL_CYL);
    let o = run(&["analyze", ds.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let t = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(t.contains("== resonance_margin:"), "{t}");
    assert!(t.contains("== eig3_re: constant over the 16 of 16 base points used: no variance to apportion, not ranked"), "{t}");
    let idx = ds.join("sensitivity").join("indices.parquet");
    let conv = ds.join("sensitivity").join("convergence.parquet");
    let (all, constant) = outputs_of(&idx);
    assert!(all.len() >= 22 && all.contains(&"resonance_margin".to_string()), "{all:?}");
    assert!(constant.contains(&"eig3_re".to_string()) && constant.contains(&"eig3_im".to_string()) && !constant.contains(&"k_hyd".to_string()), "{constant:?}");
    let (before, _) = analyze_json(&ds, &[]);
    // One output again: the others stay, the file's rows are the same set.
    let (v, _) = analyze_json(&ds, &["--outputs", "f_d_lin"]);
    assert_eq!(v["kept_outputs"].as_array().unwrap().len(), all.len() - 1);
    let (merged, constant2) = outputs_of(&idx);
    assert_eq!(merged.len(), all.len(), "{merged:?}");
    assert_eq!(constant2.len(), constant.len());
    assert_eq!(outputs_of(&conv).0.len(), all.len());
    assert_eq!(index(&v, "f_d_lin", "S1", "H", None), index(&before, "f_d_lin", "S1", "H", None));
    // Other options: replaced, and said so.
    let o = run(&["analyze", ds.to_str().unwrap(), "--outputs", "k_hyd", "--conf", "0.9"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("replaced, not merged"), "{}", text(&o));
    assert_eq!(outputs_of(&idx).0, vec!["k_hyd".to_string()]);
}

/// Issue 30, item 3: with H fixed, f_n_lin takes values 1 ulp apart over k_l and p_back
/// (relative sd 2e-16) and k_hyd is constant but for rounding: both are constant by one rule
/// (sd ≤ 1e-12 of |mean|, `hydrosweep_sensitivity::ROUNDING_SD`), reported as such and never
/// ranked (before: f_n_lin ranked k_l ST = 0.98 ± 0.11). An output that varies for real is
/// still ranked.
#[test]
fn rounding_level_outputs_are_constant_not_ranked() {
    let d = tempfile::tempdir().unwrap();
    let body = "name = \"rounding\"\n[base]\nH = 5.0\ndirection = \"hoist\"\n[sensitivity]\nmethod = \"sobol\"\nn = 256\nseed = 3\n\
                [factors]\nk_l = { uniform = [0.5, 2.0] }\np_back = { uniform = [5e5, 1.5e6] }\n";
    let out = run_spec(d.path(), "rounding", body);
    let (v, _) = analyze_json(&out, &["--outputs", "f_n_lin,k_hyd,zeta_lin"]);
    let of = |o: &str| v["outputs"].as_array().unwrap().iter().find(|x| x["output"] == o).unwrap().clone();
    for o in ["f_n_lin", "k_hyd"] {
        assert_eq!(of(o)["constant"], Value::Bool(true), "{o}: {}", of(o));
    }
    assert_eq!(of("zeta_lin")["constant"], Value::Bool(false));
    // The file lists them as constant (its rows for them are the exact 0 of "no variance", as
    // for an exactly constant output), and the varying one is not.
    let (_, constant) = outputs_of(&out.join("sensitivity").join("indices.parquet"));
    assert!(constant.contains(&"f_n_lin".to_string()) && constant.contains(&"k_hyd".to_string()), "{constant:?}");
    assert!(!constant.contains(&"zeta_lin".to_string()), "{constant:?}");
    let o = run(&["analyze", out.to_str().unwrap(), "--outputs", "f_n_lin"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("f_n_lin: constant"), "{}", text(&o));
}

/// Issue 30, item 3: intervals that rest on too little say so. Below 32 base points per
/// replicate (the smallest size whose coverage docs/SENSITIVITY.md measured) and with an
/// explicit `replicates = 1` (SALib's bootstrap) analyze warns; at 256 over 8 it does not.
#[test]
fn too_few_points_per_replicate_and_one_replicate_are_warned() {
    let d = tempfile::tempdir().unwrap();
    let spec = |n: u32, r: Option<u32>| {
        format!(
            "name = \"i\"\nmodel = \"ishigami\"\n[sensitivity]\nmethod = \"sobol\"\nn = {n}\nseed = 1\n{}[factors]\n\
             x1 = {{ uniform = [-3.14159, 3.14159] }}\nx2 = {{ uniform = [-3.14159, 3.14159] }}\nx3 = {{ uniform = [-3.14159, 3.14159] }}\n",
            r.map(|r| format!("replicates = {r}\n")).unwrap_or_default()
        )
    };
    let warnings = |name: &str, body: String| -> Vec<String> {
        let out = run_spec(d.path(), name, &body);
        let (v, _) = analyze_json(&out, &[]);
        v["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect()
    };
    let w = warnings("small", spec(64, None));
    assert!(w.iter().any(|w| w.contains("8 per replicate, below 32") && w.contains("7 degree(s) of freedom")), "{w:?}");
    let w = warnings("fine", spec(256, None));
    assert!(!w.iter().any(|w| w.contains("per replicate") || w.contains("replicates = 1")), "{w:?}");
    let w = warnings("one", spec(256, Some(1)));
    assert!(w.iter().any(|w| w.contains("replicates = 1") && w.contains("overstates")), "{w:?}");
}

/// Issue 30, item 2: failures that depend on a factor in a non-monotone way (the max-steps
/// guard at 124 fails 35 %, 0, 0, 0, 21 % of the runs by fifth of H's range) are detected and
/// the factor named with its failure rate by bin; the mean-coordinate z-test it replaces said
/// "no dependence ... detectable". Without failures nothing is said.
#[test]
fn failures_that_depend_on_a_factor_are_detected_with_their_rate_by_bin() {
    let d = tempfile::tempdir().unwrap();
    let body = |solver: &str| {
        format!(
            "name = \"f\"\n[base]\ndirection = \"hoist\"\n{solver}[sensitivity]\nmethod = \"sobol\"\nn = 512\nseed = 3\n[factors]\n\
             H = {{ uniform = [0.5, 9.5] }}\nbore = {{ uniform = [0.26, 0.34] }}\nt_end = {{ uniform = [8.0, 9.5] }}\n"
        )
    };
    let out = run_spec(d.path(), "failing", &body("[solver]\nmax_steps = 124\n"));
    let (v, _) = analyze_json(&out, &["--outputs", "f_sim"]);
    let w: Vec<String> = v["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect();
    let dep = w.iter().find(|w| w.contains("depend on the factors")).unwrap_or_else(|| panic!("not flagged: {w:?}"));
    assert!(dep.contains("H: failure rate by fifth of its range") && dep.contains("chi-square"), "{dep}");
    // Every row of f_sim carries trusted = false, in the JSON and in indices.parquet.
    let rows = v["outputs"].as_array().unwrap().iter().find(|o| o["output"] == "f_sim").unwrap()["indices"].as_array().unwrap().clone();
    assert!(!rows.is_empty() && rows.iter().all(|r| r["trusted"] == Value::Bool(false)), "{rows:?}");
    assert_eq!(trusted_of(&out.join("sensitivity").join("indices.parquet")), vec![false]);
    let out = run_spec(d.path(), "clean", &body(""));
    let (v, _) = analyze_json(&out, &["--outputs", "f_sim"]);
    let w: Vec<String> = v["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect();
    assert!(!w.iter().any(|w| w.contains("dropped") || w.contains("depend on the factors")), "{w:?}");
    assert_eq!(trusted_of(&out.join("sensitivity").join("indices.parquet")), vec![true]);
}

/// The distinct values of `indices.parquet`'s `trusted` column.
fn trusted_of(p: &Path) -> Vec<bool> {
    use arrow::array::AsArray;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let mut seen = Vec::new();
    for batch in ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).unwrap()).unwrap().build().unwrap() {
        let batch = batch.unwrap();
        for t in batch.column_by_name("trusted").expect("a trusted column").as_boolean().iter().flatten() {
            if !seen.contains(&t) {
                seen.push(t);
            }
        }
    }
    seen
}
