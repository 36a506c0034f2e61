//! Resonance margins against structural bands: a case whose f_d_lin is known falls inside, at
//! the edge of and outside a band; a sweep with `[resonance]` carries the columns.

mod common;

use common::{run, text, write_spec};

/// A number of `case --json`'s object, parsed from its text (serde's float parser may be 1 ulp
/// off; Rust's `str::parse` is exact).
fn field(json: &str, key: &str) -> String {
    let start = json.find(&format!("\"{key}\":")).unwrap_or_else(|| panic!("no {key} in {json}")) + key.len() + 3;
    json[start..].split([',', '}', '\n']).next().unwrap().trim().to_string()
}

fn case(bands: &[&str]) -> String {
    let mut args = vec!["case", "--H", "5", "--direction", "hoist", "--json"];
    for b in bands {
        args.extend(["--band", b]);
    }
    let o = run(&args);
    assert!(o.status.success(), "{}", text(&o));
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn inside_at_the_edge_of_and_outside_a_band() {
    let plain = case(&[]);
    let f: f64 = field(&plain, "f_d_lin").parse().unwrap();
    let f_sim: f64 = field(&plain, "f_sim").parse().unwrap();
    assert!((f - 3.7217).abs() < 1e-3, "f_d_lin {f}");
    assert!(!plain.contains("resonance_margin"), "no bands, no resonance columns");

    // Inside [3, 4.5]: 0.72 Hz above the lower edge, 0.78 below the upper: margin −0.72/3.72.
    let j = case(&["3.0:4.5", "11:13"]);
    let m: f64 = field(&j, "resonance_margin").parse().unwrap();
    let expect = -((f - 3.0).min(4.5 - f) / f).max((f_sim - 3.0).min(4.5 - f_sim) / f_sim);
    assert!((m - expect).abs() < 1e-12, "{m} vs {expect}");
    assert_eq!(field(&j, "resonance_band"), "\"3-4.5 Hz\"");
    assert_eq!(field(&j, "resonant"), "true");

    // At the edge: a band starting exactly at f_d_lin touches it: margin ≤ 0, resonant.
    let edge = format!("{f}:{}", f + 1.0);
    let j = case(&[&edge]);
    let m: f64 = field(&j, "resonance_margin").parse().unwrap();
    assert!(m <= 0.0 && m > -1e-5, "{m}");
    assert_eq!(field(&j, "resonant"), "true");

    // Outside: 10 % above the top of [2, f/1.1]: margin 0.1 (to the nearer of f_lin, f_sim).
    let below = format!("2:{}", f / 1.1);
    let j = case(&[&below]);
    let m: f64 = field(&j, "resonance_margin").parse().unwrap();
    let expect = ((f - f / 1.1) / f).min((f_sim - f / 1.1) / f_sim);
    assert!((m - expect).abs() < 1e-12 && (m - 0.0909).abs() < 1e-3, "{m} vs {expect}");
    assert_eq!(field(&j, "resonant"), "false");
}

#[test]
fn a_sweep_with_bands_carries_the_resonance_columns() {
    let d = tempfile::tempdir().unwrap();
    let spec = write_spec(
        d.path(),
        "r.toml",
        "name = \"r\"\n[base]\ndirection = \"hoist\"\n[[grid]]\nH = [0.5, 5.0, 9.0]\n[resonance]\nbands = [[3.0, 4.5], [11.0, 13.0]]\n",
    );
    let out = d.path().join("out");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let f = std::fs::File::open(&common::parts(&out, "runs")[0]).unwrap();
    let schema = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap().schema().clone();
    let rows = common::rows(&out, "runs");
    let (i_m, i_r, i_f) = (schema.index_of("resonance_margin").unwrap(), schema.index_of("resonant").unwrap(), schema.index_of("f_d_lin").unwrap());
    for r in &rows {
        let m = f64::from_bits(u64::from_str_radix(&r[i_m], 16).unwrap());
        let fl = f64::from_bits(u64::from_str_radix(&r[i_f], 16).unwrap());
        let inside = (3.0..=4.5).contains(&fl) || (11.0..=13.0).contains(&fl);
        assert_eq!(r[i_r] == "Some(true)", m <= 0.0);
        assert_eq!(inside, m <= 0.0, "f_d_lin {fl} margin {m}");
    }
    // H = 5 m is at 3.72 Hz: inside the first band.
    assert_eq!(rows[1][i_r], "Some(true)");
}
