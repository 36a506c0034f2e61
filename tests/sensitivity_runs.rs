//! Sensitivity designs through the runner: the dataset holds exactly the design's rows in
//! SALib's order with their provenance, resume/extend-n keep earlier runs, bad designs are
//! refused before anything is written.

mod common;

use common::{bin, rows, run, text, write_spec};
use hydrosweep::sensitivity::{Factor, Dist, SobolDesign, MorrisDesign};
use hydrosweep::study::Plan;

const SOBOL: &str = r#"
name = "gsa-small"
[base]
direction = "hoist"
[sensitivity]
method = "sobol"
n = 8
second_order = true
seed = 7
[factors]
H       = { uniform = [0.5, 9.5] }
bore    = { uniform = [0.26, 0.34] }
k_delta = { loguniform = [2e3, 4e4] }
oil     = { choice = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"] }
"#;

/// The column `name` of a dataset's rows (as exact strings), by the schema of the first part.
fn column(dir: &std::path::Path, name: &str) -> Vec<String> {
    let f = std::fs::File::open(&common::parts(dir, "runs")[0]).unwrap();
    let schema = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap().schema().clone();
    let i = schema.index_of(name).unwrap_or_else(|_| panic!("no column {name}"));
    rows(dir, "runs").into_iter().map(|r| r[i].clone()).collect()
}

fn f64s(col: &[String]) -> Vec<f64> {
    col.iter().map(|s| f64::from_bits(u64::from_str_radix(s, 16).unwrap())).collect()
}

#[test]
fn a_sobol_dataset_holds_the_design_in_salibs_order_with_its_provenance() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SOBOL);
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    // D = 4 factors, second order: 2D + 2 = 10 runs per base point, n = 8.
    let ids: Vec<u64> = column(&out, "run_id").iter().map(|s| s.parse().unwrap()).collect();
    assert_eq!(ids, (0..80).collect::<Vec<u64>>());
    let matrix = column(&out, "sa_matrix");
    let factor = column(&out, "sa_factor");
    let sample: Vec<u64> = column(&out, "sa_sample").iter().map(|s| s.parse().unwrap()).collect();
    let names = ["H", "bore", "k_delta", "oil"];
    for j in 0..8usize {
        let r = &matrix[10 * j..10 * j + 10];
        assert_eq!(r, ["A", "AB", "AB", "AB", "AB", "BA", "BA", "BA", "BA", "B"].map(String::from));
        for i in 0..4 {
            assert_eq!(factor[10 * j + 1 + i], names[i]);
            assert_eq!(factor[10 * j + 5 + i], names[i]);
        }
        assert_eq!((factor[10 * j].as_str(), factor[10 * j + 9].as_str()), ("<null>", "<null>"));
        assert!(sample[10 * j..10 * j + 10].iter().all(|&s| s == j as u64));
    }
    // The values are the design's: AB_i is A with column i from B, by the same inverse CDFs
    // (the spec's default replicates = 8: base point j is point j div 8 of scramble j mod 8).
    let design = SobolDesign::with_replicates(4, 8, true, 7, 8).unwrap();
    let h = Factor::new("H", Dist::Uniform { a: 0.5, b: 9.5 }).unwrap();
    let hs = f64s(&column(&out, "H"));
    for id in 0..80u64 {
        let row = design.row(id).unwrap();
        assert_eq!(hs[id as usize], h.ppf_f64(row.unit[0]).unwrap(), "run {id}");
    }
    let (a, b, ab_h) = (&hs[0], &hs[9], &hs[1]);
    assert_eq!(ab_h, b, "AB_H takes H from B");
    assert_ne!(a, b);
    // Every run is a real simulation at the linear prediction.
    let f_sim = f64s(&column(&out, "f_sim"));
    let f_lin = f64s(&column(&out, "f_d_lin"));
    for (s, l) in f_sim.iter().zip(&f_lin) {
        assert!((s / l - 1.0).abs() < 1e-4, "f_sim {s} vs f_d_lin {l}");
    }
}

#[test]
fn sensitivity_datasets_do_not_depend_on_threads() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(d.path(), "s.toml", SOBOL);
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    for (out, t) in [(&a, "1"), (&b, "2")] {
        let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", t]);
        assert!(o.status.success(), "{}", text(&o));
    }
    assert_eq!(rows(&a, "runs"), rows(&b, "runs"));
}

#[test]
fn extending_n_with_resume_keeps_every_earlier_run_and_equals_a_fresh_run() {
    let d = tempfile::tempdir().unwrap();
    let small = write_spec(d.path(), "s8.toml", SOBOL);
    let large = write_spec(d.path(), "s16.toml", &SOBOL.replace("n = 8", "n = 16").replace("seed = 7", "seed = 7   # doubled n"));
    let (ext, fresh) = (d.path().join("ext"), d.path().join("fresh"));
    let o = run(&["run", small.to_str().unwrap(), "--out", ext.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let before = rows(&ext, "runs");
    assert_eq!(before.len(), 80);
    // Without --resume a larger n is refused (the data would be mixed silently).
    let o = run(&["run", large.to_str().unwrap(), "--out", ext.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = run(&["run", large.to_str().unwrap(), "--out", ext.to_str().unwrap(), "--quiet", "--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["run", large.to_str().unwrap(), "--out", fresh.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let after = rows(&ext, "runs");
    assert_eq!(after.len(), 160);
    assert_eq!(after, rows(&fresh, "runs"), "extended dataset differs from a fresh n = 16 run");
    assert_eq!(&after[..80], &before[..], "the first n = 8 design's rows changed");
    let st = run(&["status", ext.to_str().unwrap()]);
    assert_eq!(st.status.code(), Some(0), "{}", text(&st));
    // A smaller n is a different plan: refused.
    let o = run(&["run", small.to_str().unwrap(), "--out", ext.to_str().unwrap(), "--quiet", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn a_morris_dataset_holds_r_trajectories_of_d_plus_1_points() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "m.toml",
        r#"
name = "screen"
[base]
direction = "lower"
[sensitivity]
method = "morris"
r = 5
levels = 4
seed = 3
[factors]
H = { uniform = [1.0, 9.0] }
k_l = { triangular = [0.5, 1.0, 1.5] }
bulk_modulus = { normal = [1.25e9, 5e7], truncate = [1.0e9, 1.5e9] }
"#,
    );
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let m = MorrisDesign::new(3, 5, 4, 3).unwrap();
    let hs = f64s(&column(&out, "H"));
    assert_eq!(hs.len(), 20);
    let h = Factor::new("H", Dist::Uniform { a: 1.0, b: 9.0 }).unwrap();
    for id in 0..20u64 {
        assert_eq!(hs[id as usize], h.ppf_f64(m.row(id).unwrap().unit[0]).unwrap());
    }
    let matrix = column(&out, "sa_matrix");
    assert!(matrix.iter().all(|x| x == "morris"));
    // Within a trajectory consecutive points differ in exactly the factor named on the later one.
    let factor = column(&out, "sa_factor");
    let cols: Vec<Vec<f64>> = ["H", "k_l", "bulk_modulus"].iter().map(|c| f64s(&column(&out, c))).collect();
    for t in 0..5 {
        assert_eq!(factor[4 * t], "<null>");
        for s in 1..4 {
            let k = 4 * t + s;
            let moved: Vec<&str> = ["H", "k_l", "bulk_modulus"].iter().enumerate().filter(|(i, _)| cols[*i][k] != cols[*i][k - 1]).map(|(_, n)| *n).collect();
            assert_eq!(moved, [factor[k].as_str()], "run {k}");
        }
    }
}

#[test]
fn a_design_that_can_produce_an_invalid_case_is_refused_before_running() {
    let d = tempfile::tempdir().unwrap();
    // rod up to 0.32 with bore down to 0.26: some samples have rod >= bore.
    let spec = write_spec(
        d.path(),
        "bad.toml",
        r#"
name = "bad"
[base]
H = 5
direction = "hoist"
[sensitivity]
method = "sobol"
n = 64
[factors]
bore = { uniform = [0.26, 0.34] }
rod = { uniform = [0.18, 0.32] }
"#,
    );
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:11: key `factors.rod`"), "{err}");
    assert!(err.contains("factors involved: rod, bore") && err.contains("cannot drop points"), "{err}");
    assert!(!out.exists(), "a refused design wrote {out:?}");
}

#[test]
fn sensitivity_specs_are_strictly_validated() {
    let d = tempfile::tempdir().unwrap();
    let head = "name = \"x\"\n[base]\nH = 5\ndirection = \"hoist\"\n";
    let cases: &[(&str, &str, &str)] = &[
        ("[sensitivity]\nmethod = \"sobol\"\nn = 100\n[factors]\nbore = { uniform = [0.26, 0.34] }\n", ":7: key `sensitivity.n`", "not a power of 2"),
        ("[sensitivity]\nmethod = \"sobl\"\n", ":6: key `sensitivity.method`", "did you mean \"sobol\""),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\nbore = { unifrom = [0.26, 0.34] }\n", "key `factors.bore.unifrom`", "did you mean `uniform`"),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\nbroe = { uniform = [0.26, 0.34] }\n", "key `factors.broe`", "did you mean `bore`"),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\nH = { uniform = [1, 2] }\n", "key `factors.H`", "also set in [base]"),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\nbore = { uniform = [0.34, 0.26] }\n", "key `factors.bore`", "bore"),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\noil = { uniform = [0, 1] }\n", "key `factors.oil`", "choice"),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\noil = { choice = [\"ISO VG33\"] }\n", "key `factors.oil.choice`", "unknown oil"),
        ("[sensitivity]\nmethod = \"morris\"\nr = 4\nn = 8\n[factors]\nbore = { uniform = [0.26, 0.34] }\n", "key `sensitivity.n`", "method = \"morris\""),
        ("[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\nbore = { uniform = [0.26, 0.34] }\n[[grid]]\nrod = [0.1]\n", "key `sensitivity`", "never both"),
        ("[sensitivity]\nmethod = \"local\"\nfactors = [\"oil\"]\n", "key `sensitivity.factors`", "not numeric"),
    ];
    for (i, (body, at, what)) in cases.iter().enumerate() {
        let spec = write_spec(d.path(), &format!("c{i}.toml"), &format!("{head}{body}"));
        let o = run(&["plan", spec.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", text(&o));
        assert!(err.contains(at) && err.contains(what), "case {i}: expected {at:?} and {what:?} in: {err}");
    }
}

#[test]
fn a_local_design_differentiates_around_base_and_the_ishigami_dataset_is_the_function() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "l.toml",
        "name = \"l\"\n[base]\nH = 5\ndirection = \"hoist\"\n[sensitivity]\nmethod = \"local\"\nfactors = [\"bore\", \"H\"]\nstep = 1e-3\n",
    );
    let plan = Plan::from_file(&spec, false).unwrap();
    assert_eq!(plan.len(), 5);
    let p = plan.params(3); // H minus
    assert_eq!((p.h, p.bore), (Some(5.0 * (1.0 - 1e-3)), 0.3));
    let p = plan.params(2); // bore plus
    assert_eq!((p.h, p.bore), (Some(5.0), 0.3 * (1.0 + 1e-3)));

    let ish = write_spec(
        d.path(),
        "i.toml",
        "name = \"i\"\nmodel = \"ishigami\"\n[sensitivity]\nmethod = \"sobol\"\nn = 16\nsecond_order = false\n[factors]\nx1 = { uniform = [-3.141592653589793, 3.141592653589793] }\nx2 = { uniform = [-3.141592653589793, 3.141592653589793] }\nx3 = { uniform = [-3.141592653589793, 3.141592653589793] }\n",
    );
    let out = d.path().join("ish");
    let o = bin().args(["run", ish.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (x1, x2, x3, y) = (f64s(&column(&out, "x1")), f64s(&column(&out, "x2")), f64s(&column(&out, "x3")), f64s(&column(&out, "y")));
    assert_eq!(y.len(), 16 * 5);
    for k in 0..y.len() {
        let exact = x1[k].sin() + 7.0 * x2[k].sin().powi(2) + 0.1 * x3[k].powi(4) * x1[k].sin();
        assert_eq!(y[k], exact, "row {k}");
    }
}

const ISHI: &str = r#"
name = "ishi-extend"
model = "ishigami"
[sensitivity]
method = "sobol"
n = 128
second_order = false
seed = 3
[factors]
x1 = { uniform = [-3.141592653589793, 3.141592653589793] }
x2 = { uniform = [-3.141592653589793, 3.141592653589793] }
x3 = { uniform = [-3.141592653589793, 3.141592653589793] }
"#;

fn already_present(o: &std::process::Output) -> u64 {
    let t = text(o);
    let i = t.find(" already present").unwrap_or_else(|| panic!("no count in {t}"));
    let start = t[..i].rfind('(').unwrap() + 1;
    t[start..i].parse().unwrap()
}

/// Issue 20, defect 7: what extending n computes, as sweeps/README says. A Sobol' dataset is cut
/// into parts of 256 base points; --resume with a larger n keeps every full part as it is and
/// recomputes a last part that was not full (n = 128 → 256 recomputes the 128 base points, with
/// the same values), so n = 256 → 512 computes only the new base points. And a smaller n, or
/// another seed, is refused with what differs.
#[test]
fn extending_n_keeps_full_parts_and_says_what_differs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ext");
    let spec = |n: u64, seed: u64| write_spec(d.path(), &format!("s{n}-{seed}.toml"), &ISHI.replace("n = 128", &format!("n = {n}")).replace("seed = 3", &format!("seed = {seed}")));
    let go = |n: u64, seed: u64, resume: bool| {
        let s = spec(n, seed);
        let mut a = vec!["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()];
        if resume {
            a.push("--resume");
        }
        run(&a)
    };
    let step = 5u64; // D + 2
    let o = go(128, 3, false);
    assert!(o.status.success(), "{}", text(&o));
    let r128 = rows(&out, "runs");
    let o = go(256, 3, true);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(already_present(&o), 0, "the partial part of n = 128 is recomputed");
    let r256 = rows(&out, "runs");
    assert_eq!(&r256[..r128.len()], &r128[..], "recomputed with the same values");
    let part0 = std::fs::read(&common::parts(&out, "runs")[0]).unwrap();
    let o = go(512, 3, true);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(already_present(&o), 256 * step, "the full part of n = 256 is kept");
    assert_eq!(std::fs::read(&common::parts(&out, "runs")[0]).unwrap(), part0, "kept part untouched");
    assert_eq!(&rows(&out, "runs")[..r256.len()], &r256[..]);
    for (n, seed, what) in [(256, 3, "n = 256 is smaller than the dataset's n = 512"), (512, 4, "seed = 4 differs from the dataset's seed = 3")] {
        let o = go(n, seed, true);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(what), "{what}: {}", text(&o));
    }
}

/// Issue 20, defects 3-5: Morris refuses a choice factor and an untruncated normal (saying
/// what to do), a uniform whose width overflows is refused, and choice weights are relative,
/// printed as probabilities by `plan`.
#[test]
fn morris_factors_overflow_and_relative_weights() {
    let d = tempfile::tempdir().unwrap();
    let plan = |name: &str, body: &str| {
        let s = write_spec(d.path(), name, body);
        run(&["plan", s.to_str().unwrap()])
    };
    let morris = "name = \"m\"\n[base]\ndirection = \"hoist\"\n[sensitivity]\nmethod = \"morris\"\nr = 4\n[factors]\nH = { uniform = [1.0, 9.0] }\n";
    for (extra, key, words) in [
        ("oil = { choice = [\"ISO VG32\", \"Skydrol LD-4\", \"Skydrol 500B-4\"] }\n", "factors.oil", "cannot be a Morris factor"),
        ("bulk_modulus = { normal = [1.25e9, 5e7] }\n", "factors.bulk_modulus", "truncate = ["),
    ] {
        let o = plan("m.toml", &format!("{morris}{extra}"));
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(key) && text(&o).contains(words), "{}", text(&o));
    }
    // Truncated, the normal is fine for Morris.
    let o = plan("m.toml", &format!("{morris}bulk_modulus = {{ normal = [1.25e9, 5e7], truncate = [1.1e9, 1.4e9] }}\n"));
    assert!(o.status.success(), "{}", text(&o));
    let sobol = "name = \"s\"\n[base]\ndirection = \"hoist\"\n[sensitivity]\nmethod = \"sobol\"\nn = 8\n[factors]\n";
    let o = plan("u.toml", &format!("{sobol}H = {{ uniform = [-1e308, 1e308] }}\n"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("factors.H") && text(&o).contains("overflows"), "{}", text(&o));
    let o = plan("w.toml", &format!("{sobol}H = {{ uniform = [1.0, 9.0] }}\noil = {{ choice = [\"ISO VG32\", \"Skydrol LD-4\"], weights = [0.5, 0.6] }}\n"));
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("\"ISO VG32\": 0.4545, \"Skydrol LD-4\": 0.5455"), "{}", text(&o));
    // And the design draws them so: over 4096 base points (A rows), 5/11 ISO VG32.
    let f = Factor::new("oil", Dist::Choice { values: vec![hydrosweep::sensitivity::FactorValue::Text("a".into()), hydrosweep::sensitivity::FactorValue::Text("b".into())], weights: Some(vec![0.5, 0.6]) }).unwrap();
    let des = SobolDesign::with_replicates(1, 4096, false, 1, 8).unwrap();
    let a = (0..4096u64).filter(|&j| f.choice_index(des.base_point(j).0[0]) == Some(0)).count() as f64 / 4096.0;
    assert!((a - 5.0 / 11.0).abs() < 2e-3, "{a}");
}

/// Factor groups in the spec: refused when a name is not a factor, a factor is in two groups,
/// a group is empty or named after another factor, or the method is not Sobol'; accepted
/// groups are printed by `plan` and tag the AB rows with the group's name.
#[test]
fn sobol_groups_in_the_spec() {
    let d = tempfile::tempdir().unwrap();
    let body = |groups: &str, method: &str| {
        format!("name = \"g\"\n[base]\ndirection = \"hoist\"\n[sensitivity]\n{method}\n{groups}\n[factors]\nH = {{ uniform = [1.0, 9.0] }}\nbore = {{ uniform = [0.26, 0.34] }}\nk_l = {{ uniform = [0.5, 1.5] }}\n")
    };
    let sobol = "method = \"sobol\"\nn = 8\nsecond_order = false";
    for (groups, words) in [
        ("groups = { geo = [\"H\", \"nope\"] }", "`nope` is not a factor"),
        ("groups = { geo = [\"H\", \"bore\"], two = [\"bore\"] }", "already in group `geo`"),
        ("groups = { geo = [] }", "empty"),
        ("groups = { k_l = [\"H\", \"bore\"] }", "outside this group"),
    ] {
        let s = write_spec(d.path(), "g.toml", &body(groups, sobol));
        let o = run(&["plan", s.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{groups}: {}", text(&o));
        assert!(text(&o).contains("sensitivity.groups") && text(&o).contains(words), "{groups}: {}", text(&o));
    }
    let s = write_spec(d.path(), "g.toml", &body("groups = { geo = [\"H\", \"bore\"] }", "method = \"morris\"\nr = 4"));
    let o = run(&["plan", s.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let s = write_spec(d.path(), "g.toml", &body("groups = { geo = [\"H\", \"bore\"] }", sobol));
    let o = run(&["plan", s.to_str().unwrap()]);
    assert!(o.status.success() && text(&o).contains("group geo: H, bore"), "{}", text(&o));
    let out = d.path().join("out");
    let o = run(&["run", s.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let f = column(&out, "sa_factor");
    assert_eq!(&f[..4], &["<null>", "geo", "k_l", "<null>"].map(String::from));
    let o = run(&["analyze", out.to_str().unwrap(), "--outputs", "k_hyd", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["factors"], serde_json::json!(["geo", "k_l"]));
    assert_eq!(v["grouped"], true);
}
