//! The distribution of one output over a sample of the factor distributions: mean, standard
//! deviation, quantiles, extremes and exceedance probabilities, each with a confidence interval.
//!
//! Every interval assumes the values are **independent draws** of the output (a Monte Carlo
//! sample); which one is used:
//!
//! | statistic | point estimate | interval |
//! |---|---|---|
//! | `mean` | sample mean | Student t: mean ± t(n−1) · s/√n (asymptotically exact for any finite-variance output) |
//! | `sd` | sample sd s (n − 1) | delta method on ln s² with the sample kurtosis (valid for any output with a finite fourth moment; no normality assumed) |
//! | `qNN` | linear interpolation between order statistics (numpy's default) | distribution-free order-statistic interval [x₍l₎, x₍u₎] with l, u from the binomial(n, p) distribution, coverage ≥ nominal for a continuous output; NaN where the sample is too small to bound it |
//! | `min`, `max` | the sample extremes | none (NaN): the sample cannot bound the support |
//! | `p_exceed` | share k/n of the values beyond the threshold | Clopper–Pearson (exact binomial), coverage ≥ nominal |
//!
//! On scrambled Sobol' points (the rows of a Saltelli or PCE design) the values are not
//! independent: for smooth outputs the errors are smaller than for Monte Carlo, so these
//! intervals are conservative: on Ishigami with 1024 points of one scrambled sequence they cover
//! 100 % of 100 seeds and are 2-43x the actual error (`examples/distribution_coverage.rs`).
//! That is why a Saltelli dataset (R ≥ 2 independently scrambled replicates) uses
//! [`distribution_replicated`]: the same point estimates, intervals from the spread of the R
//! replicate estimates, which cover at their level on QMC points.
//! Nothing here is valid for Morris or local designs, whose points are not a sample.
//!
//! Non-finite values (failed runs) are left out; `n_used` counts the rest.

use serde::Serialize;
use statrs::distribution::{Beta, ContinuousCDF, StudentsT};

use super::dist::norm_ppf;
use super::SensitivityError;

/// The quantiles reported, with their statistic names.
pub const QUANTILES: [(&str, f64); 7] =
    [("q01", 0.01), ("q05", 0.05), ("q25", 0.25), ("q50", 0.50), ("q75", 0.75), ("q95", 0.95), ("q99", 0.99)];

/// Which side of a threshold counts as exceeding it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ExceedSide {
    /// P(x > threshold) (a criterion's `max`).
    Above,
    /// P(x < threshold) (a criterion's `min`).
    Below,
}

impl ExceedSide {
    /// `above` or `below`.
    pub fn as_str(self) -> &'static str {
        match self {
            ExceedSide::Above => "above",
            ExceedSide::Below => "below",
        }
    }
}

/// One statistic of an output's distribution with its interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistStat {
    /// `mean`, `sd`, `q01` … `q99`, `min`, `max` or `p_exceed`.
    pub statistic: &'static str,
    /// The threshold of a `p_exceed` row (NaN otherwise).
    pub threshold: f64,
    /// The side of a `p_exceed` row.
    pub side: Option<ExceedSide>,
    /// The estimate.
    pub value: f64,
    /// Lower bound of the interval (NaN: none).
    pub conf_low: f64,
    /// Upper bound of the interval (NaN: none).
    pub conf_high: f64,
    /// Finite values used.
    pub n_used: u64,
}

/// Mean with its t interval at level `conf`; `(mean, lo, hi)`. Needs `x.len() >= 2` for an interval.
pub fn mean_interval(x: &[f64], conf: f64) -> (f64, f64, f64) {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, f64::NAN, f64::NAN);
    }
    let s = (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64).sqrt();
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).expect("df > 0").inverse_cdf(0.5 + conf / 2.0);
    let h = t * s / (n as f64).sqrt();
    (m, m - h, m + h)
}

/// Standard deviation with the asymptotic interval of ln s² (Var(s²) ≈ (m₄ − s⁴ (n−3)/(n−1))/n,
/// the fourth central moment m₄ from the sample); `(s, lo, hi)`. Needs `n >= 4` for an interval.
pub fn sd_interval(x: &[f64], conf: f64) -> (f64, f64, f64) {
    let n = x.len();
    if n < 2 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let nf = n as f64;
    let m = x.iter().sum::<f64>() / nf;
    let s2 = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (nf - 1.0);
    let s = s2.sqrt();
    if n < 4 || s2 == 0.0 {
        return (s, if s2 == 0.0 { 0.0 } else { f64::NAN }, if s2 == 0.0 { 0.0 } else { f64::NAN });
    }
    let m4 = x.iter().map(|v| (v - m).powi(4)).sum::<f64>() / nf;
    let var_s2 = ((m4 - s2 * s2 * (nf - 3.0) / (nf - 1.0)) / nf).max(0.0);
    let z = norm_ppf(0.5 + conf / 2.0);
    let h = z * var_s2.sqrt() / s2;
    (s, (s2.ln() - h).exp().sqrt(), (s2.ln() + h).exp().sqrt())
}

/// P[B ≤ k] for B ~ binomial(n, p).
fn binom_cdf(k: usize, n: usize, p: f64) -> f64 {
    if k >= n {
        1.0
    } else {
        statrs::function::beta::beta_reg((n - k) as f64, (k + 1) as f64, 1.0 - p)
    }
}

/// The 1-based order-statistic ranks (l, u) with P[x₍l₎ ≤ q_p ≤ x₍u₎] ≥ conf for a continuous
/// distribution: l the largest rank with P[B ≤ l−1] ≤ α/2, u the smallest with P[B ≤ u−1] ≥ 1−α/2
/// (B ~ binomial(n, p)); `None` at an end the sample cannot bound.
pub fn quantile_ranks(n: usize, p: f64, conf: f64) -> (Option<usize>, Option<usize>) {
    let a2 = (1.0 - conf) / 2.0;
    // F(k) = P[B ≤ k] is nondecreasing in k: binary searches.
    // l: largest l in 1..=n with F(l-1) <= a2.
    let lower = if binom_cdf(0, n, p) > a2 {
        None
    } else {
        let (mut lo, mut hi) = (1usize, n); // F(lo-1) <= a2 holds at lo = 1
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if binom_cdf(mid - 1, n, p) <= a2 {
                lo = mid;
            } else {
                hi = mid - 1;
            }
        }
        Some(lo)
    };
    // u: smallest u in 1..=n with F(u-1) >= 1 - a2.
    let upper = if binom_cdf(n - 1, n, p) < 1.0 - a2 {
        None
    } else {
        let (mut lo, mut hi) = (1usize, n);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if binom_cdf(mid - 1, n, p) >= 1.0 - a2 {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        Some(lo)
    };
    (lower, upper)
}

/// The p-quantile of sorted values by linear interpolation (numpy's default, Hyndman–Fan type 7).
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    let h = (n - 1) as f64 * p;
    let i = h.floor() as usize;
    if i + 1 >= n {
        return sorted[n - 1];
    }
    sorted[i] + (h - i as f64) * (sorted[i + 1] - sorted[i])
}

/// The Clopper–Pearson interval of a binomial proportion k/n at level `conf`.
pub fn clopper_pearson(k: usize, n: usize, conf: f64) -> (f64, f64) {
    let a2 = (1.0 - conf) / 2.0;
    let lo = if k == 0 { 0.0 } else { Beta::new(k as f64, (n - k + 1) as f64).expect("positive shapes").inverse_cdf(a2) };
    let hi = if k == n { 1.0 } else { Beta::new((k + 1) as f64, (n - k) as f64).expect("positive shapes").inverse_cdf(1.0 - a2) };
    (lo, hi)
}

/// Whether `x` exceeds `threshold` on `side` (strictly: the threshold itself passes).
pub fn exceeds(x: f64, threshold: f64, side: ExceedSide) -> bool {
    match side {
        ExceedSide::Above => x > threshold,
        ExceedSide::Below => x < threshold,
    }
}

/// The distribution of `output`'s finite values: mean, sd, the [`QUANTILES`], min, max, then
/// one `p_exceed` per `(threshold, side)` of `limits`, with intervals at level `conf`.
pub fn distribution(output: &str, y: &[f64], conf: f64, limits: &[(f64, ExceedSide)]) -> Result<Vec<DistStat>, SensitivityError> {
    if !(conf > 0.0 && conf < 1.0) {
        return Err(SensitivityError::InvalidOption { name: "conf", reason: format!("{conf} is outside the allowed range (0, 1)") });
    }
    let mut x: Vec<f64> = y.iter().copied().filter(|v| v.is_finite()).collect();
    if x.is_empty() {
        return Err(SensitivityError::NoValidSamples { output: output.to_string(), n: y.len() });
    }
    let n = x.len();
    let row = |statistic: &'static str, value: f64, lo: f64, hi: f64| DistStat {
        statistic,
        threshold: f64::NAN,
        side: None,
        value,
        conf_low: lo,
        conf_high: hi,
        n_used: n as u64,
    };
    let mut out = Vec::with_capacity(11 + limits.len());
    let (m, lo, hi) = mean_interval(&x, conf);
    out.push(row("mean", m, lo, hi));
    let (s, lo, hi) = sd_interval(&x, conf);
    out.push(row("sd", s, lo, hi));
    x.sort_by(f64::total_cmp);
    for (name, p) in QUANTILES {
        let (l, u) = quantile_ranks(n, p, conf);
        let lo = l.map_or(f64::NAN, |l| x[l - 1]);
        let hi = u.map_or(f64::NAN, |u| x[u - 1]);
        out.push(row(name, quantile_sorted(&x, p), lo, hi));
    }
    out.push(row("min", x[0], f64::NAN, f64::NAN));
    out.push(row("max", x[n - 1], f64::NAN, f64::NAN));
    for &(t, side) in limits {
        let k = x.iter().filter(|&&v| exceeds(v, t, side)).count();
        let (lo, hi) = clopper_pearson(k, n, conf);
        out.push(DistStat { statistic: "p_exceed", threshold: t, side: Some(side), value: k as f64 / n as f64, conf_low: lo, conf_high: hi, n_used: n as u64 });
    }
    Ok(out)
}

/// The expected number of a replicate's points beyond a quantile below which
/// [`distribution_replicated`] keeps the order-statistic interval.
pub const MIN_TAIL_POINTS: f64 = 5.0;

/// The distribution of `output` over a sample made of `replicates` independent randomized-QMC
/// replicates (`replicate[i]` ∈ 0..R the replicate of value `i`): the point estimates are those
/// of [`distribution`] on all finite values; the interval of `mean`, `sd`, every quantile and
/// every `p_exceed` is value ± t_{R−1}((1 + conf)/2) · s/√R, s the standard deviation of the R
/// replicate estimates of the same statistic (each on its replicate's finite values), as for the
/// Sobol' indices. Points of one scrambled Sobol' sequence are not independent, so the
/// independent-draw intervals of [`distribution`] overstate their error several times (measured:
/// `examples/distribution_coverage.rs`); independent replicates do not.
///
/// Fallbacks, to the independent-draw interval of [`distribution`] (conservative on QMC
/// points): fewer than 2 replicates, a replicate with fewer than 2 finite values, a quantile
/// q_p with fewer than [`MIN_TAIL_POINTS`] of a replicate's points beyond it (min(p, 1 − p) · m
/// < 5, m the smallest replicate: a replicate's q01 from 128 points interpolates its two lowest
/// values, and their spread covered only 87 % of 100 seeds), and a `p_exceed` with no exceedance or no non-exceedance in some replicate (a spread of counts
/// that are mostly zero says nothing: Clopper–Pearson on the pooled count bounds a rare event),
/// and a quantile or `p_exceed` whose R replicate estimates are all equal (no spread to scale).
/// Probability bounds are clipped to [0, 1]; `min` and `max` keep no interval.
pub fn distribution_replicated(
    output: &str,
    y: &[f64],
    replicate: &[usize],
    replicates: usize,
    conf: f64,
    limits: &[(f64, ExceedSide)],
) -> Result<Vec<DistStat>, SensitivityError> {
    let mut out = distribution(output, y, conf, limits)?;
    if replicates < 2 || replicate.len() != y.len() {
        return Ok(out);
    }
    let mut groups: Vec<Vec<f64>> = vec![Vec::new(); replicates];
    for (&v, &r) in y.iter().zip(replicate) {
        if v.is_finite() && r < replicates {
            groups[r].push(v);
        }
    }
    if groups.iter().any(|g| g.len() < 2) {
        return Ok(out);
    }
    let per: Vec<Vec<DistStat>> = groups.iter().map(|g| distribution(output, g, conf, limits)).collect::<Result<_, _>>()?;
    let rf = replicates as f64;
    let min_len = groups.iter().map(Vec::len).min().unwrap_or(0) as f64;
    let t = StudentsT::new(0.0, 1.0, rf - 1.0).expect("df > 0").inverse_cdf(0.5 + conf / 2.0);
    for (i, st) in out.iter_mut().enumerate() {
        if st.statistic == "min" || st.statistic == "max" {
            continue;
        }
        let vals: Vec<f64> = per.iter().map(|p| p[i].value).collect();
        if st.statistic == "p_exceed" && vals.iter().any(|&p| p == 0.0 || p == 1.0) {
            continue;
        }
        if let Some(&(_, p)) = QUANTILES.iter().find(|(name, _)| *name == st.statistic) {
            if p.min(1.0 - p) * min_len < MIN_TAIL_POINTS {
                continue;
            }
        }
        let m = vals.iter().sum::<f64>() / rf;
        let s = (vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (rf - 1.0)).sqrt();
        if s == 0.0 && st.statistic != "mean" && st.statistic != "sd" {
            // Replicates that agree exactly (equal counts, a quantile on the same value): no
            // spread to scale, keep the independent-draw interval.
            continue;
        }
        let h = t * s / rf.sqrt();
        let (mut lo, mut hi) = (st.value - h, st.value + h);
        if st.statistic == "p_exceed" {
            lo = lo.max(0.0);
            hi = hi.min(1.0);
        }
        st.conf_low = lo;
        st.conf_high = hi;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomial_ranks_match_direct_sums() {
        // n = 20, p = 0.5, 95 %: the classical median interval is [x(6), x(15)] (coverage 95.86 %).
        assert_eq!(quantile_ranks(20, 0.5, 0.95), (Some(6), Some(15)));
        // Too few points to bound q01 at n = 20.
        assert_eq!(quantile_ranks(20, 0.01, 0.95).0, None);
        // The exact coverage of the ranks is at least the nominal level.
        // (n = 50 cannot bound q05 from below: P[B = 0] = 0.95^50 = 0.077 > 2.5 %.)
        assert_eq!(quantile_ranks(50, 0.05, 0.95).0, None);
        for &(n, p) in &[(100usize, 0.05), (256, 0.25), (1000, 0.99)] {
            let (l, u) = quantile_ranks(n, p, 0.95);
            let (l, u) = (l.unwrap(), u.unwrap());
            let cov = binom_cdf(u - 1, n, p) - binom_cdf(l - 1, n, p);
            assert!(cov >= 0.95, "n {n} p {p}: {cov}");
            // …and tight: widening by one rank less on both sides would lose it.
            let shrunk = binom_cdf(u - 2, n, p) - binom_cdf(l, n, p);
            assert!(shrunk < 0.95, "n {n} p {p}: {shrunk}");
        }
    }

    #[test]
    fn clopper_pearson_closed_forms() {
        // k = 0: upper bound 1 − (α/2)^(1/n).
        let (lo, hi) = clopper_pearson(0, 100, 0.95);
        assert_eq!(lo, 0.0);
        assert!((hi - (1.0 - 0.025f64.powf(0.01))).abs() < 1e-10, "{hi}");
        // k = n: lower bound (α/2)^(1/n).
        let (lo, hi) = clopper_pearson(100, 100, 0.95);
        assert!((lo - 0.025f64.powf(0.01)).abs() < 1e-10 && hi == 1.0);
    }

    #[test]
    fn quantile_type_7_and_mean_interval() {
        let s = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&s, 0.5), 2.5);
        assert_eq!(quantile_sorted(&s, 0.25), 1.75);
        assert_eq!(quantile_sorted(&s, 1.0), 4.0);
        assert_eq!(quantile_sorted(&s, 0.0), 1.0);
        // numpy.quantile([1, 2, 3, 4], 0.025) = 1.075 (the bootstrap's percentile bounds).
        assert!((quantile_sorted(&s, 0.025) - 1.075).abs() < 1e-15);
        // t(3) 97.5 % = 3.182446305284263; mean 2.5, s = 1.2909944487358056.
        let (m, lo, _) = mean_interval(&s, 0.95);
        assert!((m - lo - 3.182446305284263 * 1.2909944487358056 / 2.0).abs() < 1e-9);
    }

    #[test]
    fn failed_values_are_left_out() {
        let y = [1.0, f64::NAN, 3.0, f64::INFINITY, 2.0];
        let d = distribution("y", &y, 0.95, &[(2.0, ExceedSide::Above), (2.0, ExceedSide::Below)]).unwrap();
        assert!(d.iter().all(|r| r.n_used == 3));
        assert_eq!(d[0].value, 2.0);
        let p: Vec<f64> = d.iter().filter(|r| r.statistic == "p_exceed").map(|r| r.value).collect();
        assert_eq!(p, vec![1.0 / 3.0, 1.0 / 3.0], "the threshold itself does not exceed");
        assert!(distribution("y", &[f64::NAN], 0.95, &[]).is_err());
    }

    #[test]
    fn replicate_intervals_and_their_fallbacks() {
        // 4 replicates of 40 values: replicate r holds r + 0.5·k/40 (k = 0..40) and one 100 in
        // replicate 0 only (exceeding 50 is seen by one replicate: Clopper-Pearson fallback).
        let mut y = Vec::new();
        let mut rep = Vec::new();
        for r in 0..4usize {
            for k in 0..40 {
                y.push(r as f64 + 0.5 * k as f64 / 40.0 + if r == 0 && k == 39 { 100.0 } else { 0.0 });
                rep.push(r);
            }
        }
        let limits = [(50.0, ExceedSide::Above), (1.0, ExceedSide::Above)];
        let d = distribution_replicated("y", &y, &rep, 4, 0.95, &limits).unwrap();
        let plain = distribution("y", &y, 0.95, &limits).unwrap();
        for (a, b) in d.iter().zip(&plain) {
            assert_eq!(a.value, b.value, "{}: the same point estimate", a.statistic);
        }
        // mean: value ± t_3 · s/2, s the sd of the 4 replicate means.
        let means: Vec<f64> = (0..4).map(|r| y[r * 40..(r + 1) * 40].iter().sum::<f64>() / 40.0).collect();
        let m = means.iter().sum::<f64>() / 4.0;
        let s = (means.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / 3.0).sqrt();
        let h = 3.182446305284263 * s / 2.0;
        assert!((d[0].conf_high - d[0].value - h).abs() < 1e-12 && (d[0].value - d[0].conf_low - h).abs() < 1e-12, "{:?}", d[0]);
        let find = |st: &str, t: f64| d.iter().position(|x| x.statistic == st && (st != "p_exceed" || x.threshold == t)).unwrap();
        // q05: 0.05 · 40 = 2 < 5 points beyond it: the order-statistic interval is kept.
        let q05 = find("q05", 0.0);
        assert_eq!((d[q05].conf_low, d[q05].conf_high), (plain[q05].conf_low, plain[q05].conf_high));
        // q50 is replicated: symmetric around the estimate.
        let q50 = find("q50", 0.0);
        assert!((d[q50].conf_high - d[q50].value - (d[q50].value - d[q50].conf_low)).abs() < 1e-12);
        assert_ne!(d[q50].conf_low, plain[q50].conf_low);
        // P[y > 50]: replicates 1-3 see none: Clopper-Pearson on the pooled count.
        let p50 = find("p_exceed", 50.0);
        assert_eq!((d[p50].conf_low, d[p50].conf_high), (plain[p50].conf_low, plain[p50].conf_high));
        // P[y > 1]: 1/40, 39/40, 1, 1 by replicate: replicates 2 and 3 never pass, the fallback too.
        let p1 = find("p_exceed", 1.0);
        assert_eq!((d[p1].conf_low, d[p1].conf_high), (plain[p1].conf_low, plain[p1].conf_high));
        // Overlapping replicates (r holds (k + r/4)/40, its r lowest moved up by 0.5): 19, 21, 22
        // and 23 of 40 above 0.5: replicated, symmetric around k/n, inside [0, 1], not
        // Clopper-Pearson; with equal counts (no spread) the fallback.
        let y2: Vec<f64> = (0..4).flat_map(|r| (0..40).map(move |k| (k as f64 + r as f64 / 4.0) / 40.0 + if k < r { 0.5 } else { 0.0 })).collect();
        let lim2 = [(0.5, ExceedSide::Above)];
        let d2 = distribution_replicated("y", &y2, &rep, 4, 0.95, &lim2).unwrap();
        let cp = distribution("y", &y2, 0.95, &lim2).unwrap();
        let (p, c) = (d2.last().unwrap(), cp.last().unwrap());
        assert!(p.conf_low >= 0.0 && p.conf_high <= 1.0 && p.conf_low < p.value && p.value < p.conf_high, "{p:?}");
        assert!((p.conf_high - p.value - (p.value - p.conf_low)).abs() < 1e-12 && p.conf_low != c.conf_low, "{p:?} {c:?}");
        let y3: Vec<f64> = (0..4).flat_map(|r| (0..40).map(move |k| (k as f64 + 0.1 + r as f64 / 8.0) / 40.0)).collect();
        let (p3, c3) = (distribution_replicated("y", &y3, &rep, 4, 0.95, &lim2).unwrap(), distribution("y", &y3, 0.95, &lim2).unwrap());
        assert!(p3.last().unwrap().conf_high > p3.last().unwrap().value, "no zero-width interval");
        assert_eq!(p3.last().unwrap().conf_low, c3.last().unwrap().conf_low);
        // One replicate: the independent-draw intervals.
        let one = distribution_replicated("y", &y, &vec![0; y.len()], 1, 0.95, &limits).unwrap();
        assert_eq!(format!("{one:?}"), format!("{plain:?}"));
    }
}
