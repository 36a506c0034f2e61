//! The distribution of an output (`sensitivity::distribution`, `analyze`'s
//! `distribution.parquet`): interval coverage on Ishigami against a brute-force reference, and
//! the exceedance probability of a `[criteria]` limit through the binary.

mod common;

use common::{run, text, write_spec};
use hydrosweep::sensitivity::distribution::{distribution, distribution_replicated, ExceedSide};
use hydrosweep::sensitivity::{SobolDesign, SobolSequence};
use serde_json::Value;
use std::f64::consts::PI;

fn ishigami(u: &[f64]) -> f64 {
    let x: Vec<f64> = u.iter().map(|&v| -PI + 2.0 * PI * v).collect();
    x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
}

/// splitmix64 → uniform (0, 1): independent points, what the intervals assume.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn ishigami(&mut self) -> f64 {
        let u = [self.next(), self.next(), self.next()];
        ishigami(&u)
    }
}

/// P[y > t] of Ishigami by brute force on m independent points.
fn brute_force_exceed(t: f64, m: usize) -> f64 {
    let mut r = Rng(0xC0FFEE);
    (0..m).filter(|_| r.ishigami() > t).count() as f64 / m as f64
}

const LIMITS: [(f64, ExceedSide); 2] = [(10.0, ExceedSide::Above), (-2.0, ExceedSide::Below)];

/// Over 200 seeds of 256 independent points (a NaN bound counts as open), every nominal 95 % interval (mean, sd, the seven
/// quantiles, two exceedances) covers the brute-force value in 90-99 % of the seeds.
#[test]
fn intervals_cover_at_their_nominal_level_on_independent_points() {
    let mut r = Rng(0xDEAD_BEEF);
    let big: Vec<f64> = (0..2_000_000).map(|_| r.ishigami()).collect();
    let truth = distribution("y", &big, 0.95, &LIMITS).unwrap();
    drop(big);
    let var = 49.0 / 8.0 + 0.1 * PI.powi(4) / 5.0 + 0.01 * PI.powi(8) / 18.0 + 0.5;
    let seeds = 200;
    let mut hits = vec![0u32; truth.len()];
    for s in 0..seeds {
        let mut r = Rng(1000 + s);
        let y: Vec<f64> = (0..256).map(|_| r.ishigami()).collect();
        let d = distribution("y", &y, 0.95, &LIMITS).unwrap();
        for (i, st) in d.iter().enumerate() {
            let t = match st.statistic {
                "mean" => 3.5,
                "sd" => var.sqrt(),
                _ => truth[i].value,
            };
            // A NaN bound: the sample does not bound that side (q01 needs n ≥ 367 at 95 %).
            if !(st.conf_low > t) && !(t > st.conf_high) {
                hits[i] += 1;
            }
        }
    }
    for (i, st) in truth.iter().enumerate() {
        if st.statistic == "min" || st.statistic == "max" {
            assert!(st.conf_low.is_nan() && st.conf_high.is_nan(), "no interval for the extremes");
            continue;
        }
        let cov = hits[i] as f64 / seeds as f64;
        eprintln!("{} {:?} {}: coverage {cov}", st.statistic, st.side, st.threshold);
        assert!((0.90..=0.99).contains(&cov), "{} {:?}: coverage {cov}", st.statistic, st.side);
    }
}

/// What `analyze` does on a Saltelli dataset: the A rows of N = 1024 base points in R = 8
/// replicates, intervals from the replicate spread. Over 100 seeds the statistics with a
/// replicate interval cover the brute-force values in 90-98 % pooled (binomial sd of 900
/// intervals ≈ 0.7 %, correlated within a seed), each at least 85 % (sd 2.2 %). On one scrambled
/// sequence of the same 1024 points the independent-draw intervals cover every seed and the
/// mean's is far wider than its error: the defect the replicates fix. Full figures (200 seeds,
/// N = 8192): `cargo run --release --example distribution_coverage`.
#[test]
fn replicate_intervals_cover_at_their_nominal_level_on_sobol_points() {
    let mut r = Rng(0xDEAD_BEEF);
    let big: Vec<f64> = (0..2_000_000).map(|_| r.ishigami()).collect();
    let truth = distribution("y", &big, 0.95, &LIMITS).unwrap();
    drop(big);
    let var = 49.0 / 8.0 + 0.1 * PI.powi(4) / 5.0 + 0.01 * PI.powi(8) / 18.0 + 0.5;
    let reference = |st: &str, i: usize| match st {
        "mean" => 3.5,
        "sd" => var.sqrt(),
        _ => truth[i].value,
    };
    let (n, seeds) = (1024u64, 100u64);
    // Replicated statistics: mean, sd, q05 … q95 (q01 and q99 have 1.3 expected points of a
    // 128-point replicate beyond them: order-statistic fallback), both exceedances.
    let replicated = ["mean", "sd", "q05", "q25", "q50", "q75", "q95", "p_exceed"];
    let mut hits = vec![0u32; truth.len()];
    let (mut err_mean, mut hw_mean) = (0.0, 0.0);
    let mut single_hits = vec![0u32; truth.len()];
    let (mut single_err, mut single_hw) = (0.0, 0.0);
    for s in 0..seeds {
        let des = SobolDesign::with_replicates(3, n, false, 500 + s, 8).unwrap();
        let step = des.layout().step() as u64;
        let mut u = [0.0; 3];
        let y: Vec<f64> = (0..n)
            .map(|j| {
                des.row_into(j * step, &mut u).unwrap();
                ishigami(&u)
            })
            .collect();
        let rep: Vec<usize> = (0..n as usize).map(|j| des.layout().replicate(j)).collect();
        let d = distribution_replicated("y", &y, &rep, 8, 0.95, &LIMITS).unwrap();
        let plain = distribution("y", &y, 0.95, &LIMITS).unwrap();
        for (i, st) in d.iter().enumerate() {
            let t = reference(st.statistic, i);
            assert_eq!(st.value, plain[i].value, "the same point estimates");
            if st.conf_low <= t && t <= st.conf_high {
                hits[i] += 1;
            }
        }
        err_mean += (d[0].value - 3.5f64).powi(2);
        hw_mean += (d[0].conf_high - d[0].conf_low) / 2.0;
        let seq = SobolSequence::new(3, 500 + s).unwrap();
        let y1: Vec<f64> = (0..n)
            .map(|i| {
                seq.point(i, &mut u);
                ishigami(&u)
            })
            .collect();
        let one = distribution("y", &y1, 0.95, &LIMITS).unwrap();
        for (i, st) in one.iter().enumerate() {
            let t = reference(st.statistic, i);
            if !(st.conf_low > t) && !(t > st.conf_high) {
                single_hits[i] += 1;
            }
        }
        single_err += (one[0].value - 3.5f64).powi(2);
        single_hw += (one[0].conf_high - one[0].conf_low) / 2.0;
    }
    let (mut pooled, mut count) = (0u32, 0u32);
    for (i, st) in truth.iter().enumerate() {
        if !replicated.contains(&st.statistic) {
            continue;
        }
        let cov = hits[i] as f64 / seeds as f64;
        eprintln!("{} {:?}: replicate coverage {cov}", st.statistic, st.side);
        assert!(cov >= 0.85, "{} {:?}: coverage {cov}", st.statistic, st.side);
        pooled += hits[i];
        count += seeds as u32;
    }
    let pooled = pooled as f64 / count as f64;
    let ratio = hw_mean / seeds as f64 / (1.96 * (err_mean / seeds as f64).sqrt());
    let single_ratio = single_hw / seeds as f64 / (1.96 * (single_err / seeds as f64).sqrt());
    eprintln!("pooled {pooled:.3}; mean half-width / 1.96 rmse: replicates {ratio:.2}, one sequence {single_ratio:.2}");
    assert!((0.90..=0.98).contains(&pooled), "pooled coverage {pooled}");
    assert!((0.7..=1.5).contains(&ratio), "replicate width ratio {ratio}");
    assert!(single_ratio > 5.0, "one sequence: the independent-draw interval of the mean is {single_ratio}x its error");
    assert!(single_hits[0] as u64 == seeds, "and covers every seed");
}

/// `[criteria] y = { max = 10 }` on an Ishigami PCE dataset: P[y > 10] in
/// `distribution.parquet` / the JSON report contains the brute-force probability.
#[test]
fn p_exceed_through_the_binary_agrees_with_brute_force() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "ish.toml",
        r#"
name = "ish-dist"
model = "ishigami"
[sensitivity]
method = "pce"
n = 1024
seed = 3
[factors]
x1 = { uniform = [-3.141592653589793, 3.141592653589793] }
x2 = { uniform = [-3.141592653589793, 3.141592653589793] }
x3 = { uniform = [-3.141592653589793, 3.141592653589793] }
[criteria]
y = { min = -2.0, max = 10.0 }
"#,
    );
    let out = tmp.path().join("ish");
    let o = run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["analyze", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let d = &v["distribution"];
    assert_eq!(d["sample_points"], 1024);
    let stats = d["statistics"].as_array().unwrap();
    assert_eq!(stats.len(), 13, "11 statistics and 2 exceedances");
    let p = stats.iter().find(|r| r["statistic"] == "p_exceed" && r["side"] == "above").unwrap();
    assert_eq!(p["threshold"], 10.0);
    let truth = brute_force_exceed(10.0, 4_000_000);
    let (lo, hi) = (p["conf_low"].as_f64().unwrap(), p["conf_high"].as_f64().unwrap());
    assert!(lo <= truth && truth <= hi, "P[y > 10] = {truth} outside [{lo}, {hi}] (estimate {})", p["value"]);
    assert!(hi - lo < 0.03, "a useful interval: [{lo}, {hi}]");
    let below = stats.iter().find(|r| r["statistic"] == "p_exceed" && r["side"] == "below").unwrap();
    let mut r = Rng(0xC0FFEE);
    let truth_below = (0..4_000_000).filter(|_| r.ishigami() < -2.0).count() as f64 / 4e6;
    assert!(below["conf_low"].as_f64().unwrap() <= truth_below && truth_below <= below["conf_high"].as_f64().unwrap());
    // The file has the same rows and the documented columns.
    let path = out.join("sensitivity").join("distribution.parquet");
    let rows = common::rows_of_file(&path);
    assert_eq!(rows.len(), 13);
    let text_out = run(&["analyze", out.to_str().unwrap()]);
    let t = String::from_utf8_lossy(&text_out.stdout);
    assert!(t.contains("P[y > 10.0000]") && t.contains("distribution over 1024 sample points"), "{t}");
}

/// Morris points are not a sample of the factors: no distribution, a note says why.
#[test]
fn morris_has_no_distribution() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(
        tmp.path(),
        "m.toml",
        r#"
name = "ish-morris"
model = "ishigami"
[sensitivity]
method = "morris"
r = 10
[factors]
x1 = { uniform = [-3.141592653589793, 3.141592653589793] }
x2 = { uniform = [-3.141592653589793, 3.141592653589793] }
x3 = { uniform = [-3.141592653589793, 3.141592653589793] }
"#,
    );
    let out = tmp.path().join("m");
    assert!(run(&["run", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]).status.success());
    let o = run(&["analyze", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["distribution"]["note"].as_str().unwrap().contains("not a sample"), "{}", v["distribution"]);
    assert!(!out.join("sensitivity").join("distribution.parquet").exists());
    let o = run(&["analyze", out.to_str().unwrap(), "--pce"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--pce"), "{}", text(&o));
}
