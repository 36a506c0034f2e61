//! Estimators: Sobol' indices (with bootstrap CIs and convergence), Morris elementary-effect
//! statistics, local elasticities.
//!
//! Outputs come in `run_id` order, one `f64` per row; a failed run is given as NaN (any
//! non-finite value counts as failed). A base point (Sobol') or trajectory (Morris) with any
//! failed row is dropped **for that output only**; the result reports `n_used`, and the caller
//! decides whether the dropped share warrants a warning. When nothing is left the error names
//! the output.
//!
//! Bootstrap resample b draws its indices from its own stream (seed, b), and resamples are
//! evaluated independently (in parallel with rayon) and collected in order, so intervals are
//! identical for a seed whatever the number of threads. Unlike SALib, a seed of 0 is a seed
//! like any other (SALib's `seed=0` silently falls back to numpy's global RNG).

use rayon::prelude::*;
use serde::Serialize;

use super::design::{LocalDesign, MorrisDesign, SaltelliLayout};
use super::dist::norm_ppf;
use super::rng::{stream, SplitMix64};
use super::SensitivityError;

const TAG_SOBOL_BOOT: u64 = 0xB007_5081_0000_0001;
const TAG_MORRIS_BOOT: u64 = 0xB007_3022_0000_0002;

/// Bootstrap settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BootstrapOptions {
    /// Number of resamples (SALib's `num_resamples`, default 100); below 2 the interval
    /// fields are NaN.
    pub resamples: usize,
    /// Confidence level in (0, 1) (default 0.95).
    pub conf_level: f64,
    /// Seed of the resampling streams.
    pub seed: u64,
}

impl Default for BootstrapOptions {
    fn default() -> Self {
        BootstrapOptions { resamples: 100, conf_level: 0.95, seed: 0 }
    }
}

impl BootstrapOptions {
    fn check(&self) -> Result<(), SensitivityError> {
        if !(self.conf_level > 0.0 && self.conf_level < 1.0) {
            return Err(SensitivityError::InvalidOption {
                name: "conf_level",
                reason: format!("{} must lie in (0, 1)", self.conf_level),
            });
        }
        Ok(())
    }

    /// The normal quantile Z = Φ⁻¹(½ + level/2) of the half-widths.
    pub fn z(&self) -> f64 {
        norm_ppf(0.5 + self.conf_level / 2.0)
    }
}

/// A point estimate with its bootstrap uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The estimate from all used samples.
    pub value: f64,
    /// Normal-approximation half-width, Z · sd(bootstrap estimates) with ddof 1 — SALib's
    /// `*_conf` convention.
    pub conf: f64,
    /// Lower percentile bound of the bootstrap estimates, quantile (1 − level)/2 (linear
    /// interpolation, numpy's default).
    pub lo: f64,
    /// Upper percentile bound, quantile (1 + level)/2.
    pub hi: f64,
}

impl Estimate {
    fn from_boot(value: f64, boot: &mut [f64], opts: &BootstrapOptions) -> Self {
        if boot.len() < 2 || boot.iter().any(|x| !x.is_finite()) {
            return Estimate { value, conf: f64::NAN, lo: f64::NAN, hi: f64::NAN };
        }
        let n = boot.len() as f64;
        let mean = boot.iter().sum::<f64>() / n;
        let var = boot.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        boot.sort_by(|a, b| a.total_cmp(b));
        let a = 1.0 - opts.conf_level;
        Estimate {
            value,
            conf: opts.z() * var.sqrt(),
            lo: quantile_sorted(boot, a / 2.0),
            hi: quantile_sorted(boot, 1.0 - a / 2.0),
        }
    }

    /// The randomized-QMC interval: `value ± t · sd(reps) / √R` with Student's t quantile of
    /// R − 1 degrees of freedom at (1 + level)/2, `reps` the estimates of the R independent
    /// replicates (NaN with fewer than 2).
    fn from_replicates(value: f64, reps: &[f64], opts: &BootstrapOptions) -> Self {
        let r = reps.len();
        if r < 2 || reps.iter().any(|x| !x.is_finite()) {
            return Estimate { value, conf: f64::NAN, lo: f64::NAN, hi: f64::NAN };
        }
        let rf = r as f64;
        let mean = reps.iter().sum::<f64>() / rf;
        let var = reps.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (rf - 1.0);
        let conf = student_t_ppf(0.5 + opts.conf_level / 2.0, rf - 1.0) * (var / rf).sqrt();
        Estimate { value, conf, lo: value - conf, hi: value + conf }
    }

    fn exact(value: f64) -> Self {
        Estimate { value, conf: 0.0, lo: value, hi: value }
    }

    /// Whether `x` lies within `value ± conf`.
    pub fn normal_covers(&self, x: f64) -> bool {
        (x - self.value).abs() <= self.conf
    }

    /// Whether `x` lies within `[lo, hi]`.
    pub fn percentile_covers(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// Student's t quantile at probability `p` with `dof` degrees of freedom.
pub fn student_t_ppf(p: f64, dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, dof).expect("dof > 0").inverse_cdf(p)
}

/// Quantile `q` of sorted data by linear interpolation (numpy's default method).
fn quantile_sorted(x: &[f64], q: f64) -> f64 {
    let h = (x.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(x.len() - 1);
    x[lo] + (h - lo as f64) * (x[hi] - x[lo])
}

/// Second-order index of a factor pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairEstimate {
    /// First factor (i < j).
    pub i: usize,
    /// Second factor.
    pub j: usize,
    /// S_ij.
    pub estimate: Estimate,
}

/// Sobol' indices of one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SobolIndices {
    /// The output's name.
    pub output: String,
    /// Base points in the analysed rows.
    pub n: usize,
    /// Base points used (all rows finite).
    pub n_used: usize,
    /// The output was constant over the used rows: every index is reported as 0 (SALib would
    /// divide by a zero standard deviation and return NaN).
    pub constant: bool,
    /// First-order indices S1, one per factor.
    pub s1: Vec<Estimate>,
    /// Total-order indices ST, one per factor.
    pub st: Vec<Estimate>,
    /// Second-order indices S_ij for i < j in SALib's order (i ascending, then j), empty
    /// without the BA rows.
    pub s2: Vec<PairEstimate>,
}

impl SobolIndices {
    /// Base points dropped for failed rows.
    pub fn n_dropped(&self) -> usize {
        self.n - self.n_used
    }

    /// Share of base points dropped, in [0, 1).
    pub fn dropped_fraction(&self) -> f64 {
        self.n_dropped() as f64 / self.n as f64
    }

    /// S_ij (either order), if computed.
    pub fn s2(&self, i: usize, j: usize) -> Option<&Estimate> {
        let (i, j) = if i < j { (i, j) } else { (j, i) };
        self.s2.iter().find(|p| p.i == i && p.j == j).map(|p| &p.estimate)
    }
}

/// Standardised A, B, AB, BA values of the used base points.
struct SaltelliData {
    d: usize,
    second: bool,
    a: Vec<f64>,
    b: Vec<f64>,
    /// Row-major `m × d`.
    ab: Vec<f64>,
    ba: Vec<f64>,
}

/// Raw indices from one (re)sample.
struct Raw {
    s1: Vec<f64>,
    st: Vec<f64>,
    s2: Vec<f64>,
}

impl SaltelliData {
    fn pairs(&self) -> usize {
        if self.second {
            self.d * (self.d - 1) / 2
        } else {
            0
        }
    }

    /// The estimators on base points `idx(0..m)`.
    fn estimate(&self, m: usize, idx: impl Fn(usize) -> usize) -> Raw {
        let d = self.d;
        let np = self.pairs();
        // V = var(A ∪ B), ddof 0, two-pass.
        let mut sum = 0.0;
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..m {
            let j = idx(k);
            let (a, b) = (self.a[j], self.b[j]);
            sum += a + b;
            min = min.min(a).min(b);
            max = max.max(a).max(b);
        }
        if max - min == 0.0 {
            // SALib: constant A ∪ B gives 0 for every estimator.
            return Raw { s1: vec![0.0; d], st: vec![0.0; d], s2: vec![0.0; np] };
        }
        let mean = sum / (2 * m) as f64;
        let mut ss = 0.0;
        let mut s1 = vec![0.0; d];
        let mut st = vec![0.0; d];
        let mut s2 = vec![0.0; np];
        for k in 0..m {
            let j = idx(k);
            let (a, b) = (self.a[j], self.b[j]);
            ss += (a - mean) * (a - mean) + (b - mean) * (b - mean);
            let ab = &self.ab[j * d..(j + 1) * d];
            for i in 0..d {
                s1[i] += b * (ab[i] - a);
                st[i] += (a - ab[i]) * (a - ab[i]);
            }
            if self.second {
                let ba = &self.ba[j * d..(j + 1) * d];
                let ab_ = a * b;
                let mut p = 0;
                for i in 0..d {
                    for jj in i + 1..d {
                        s2[p] += ba[i] * ab[jj] - ab_;
                        p += 1;
                    }
                }
            }
        }
        let v = ss / (2 * m) as f64;
        let mf = m as f64;
        for i in 0..d {
            s1[i] = s1[i] / mf / v;
            st[i] = 0.5 * (st[i] / mf) / v;
        }
        let mut p = 0;
        for i in 0..d {
            for jj in i + 1..d {
                if self.second {
                    s2[p] = s2[p] / mf / v - s1[i] - s1[jj];
                    p += 1;
                }
            }
        }
        Raw { s1, st, s2 }
    }
}

fn resample_indices(rng: &mut SplitMix64, m: usize) -> Vec<usize> {
    (0..m).map(|_| rng.below(m as u64) as usize).collect()
}

/// Sobol' first-, total- and (with BA rows) second-order indices of one output, with
/// bootstrap confidence intervals over base points.
///
/// `y` holds the output of every row of a Saltelli design with `layout`, in `run_id` order
/// (a whole number of base-point blocks; any prefix of blocks is itself a valid design).
/// The point estimates are SALib 1.5/1.6's `SALib.analyze.sobol.analyze` exactly:
///
/// 1. standardise over all used rows, `y ← (y − mean) / std` (ddof 0);
/// 2. V = var(f_A ∪ f_B) (ddof 0) of the standardised values;
/// 3. S1_i = mean(f_B (f_ABi − f_A)) / V (Saltelli et al. 2010);
/// 4. ST_i = mean((f_A − f_ABi)²) / (2V) (Jansen 1999);
/// 5. S_ij = mean(f_BAi f_ABj − f_A f_B) / V − S1_i − S1_j (Saltelli 2002).
///
/// **Intervals.** With R ≥ 2 replicates ([`SaltelliLayout::replicates`], independently
/// scrambled sequences) the interval is randomized-QMC: 2–5 are evaluated on each replicate's
/// used base points alone (V included), and the half-width is `t_{R−1} · sd / √R` of those R
/// estimates (Student's t at (1 + level)/2, `lo`/`hi` = value ∓ conf), centred on the pooled
/// estimate above. Its coverage is measured in `examples/coverage.rs` (see docs/MODEL.md).
/// With R = 1 (one scrambled sequence) the interval is SALib's bootstrap: each resample
/// redraws N_used base points with replacement and recomputes 2–5 on them (V included). The
/// bootstrap assumes independent points; on a scrambled Sobol' sequence it overstates the
/// error many times over (the points are far more even than independent draws), so it is
/// kept only for compatibility and for independent samples.
pub fn sobol_indices(
    output: &str,
    layout: SaltelliLayout,
    y: &[f64],
    opts: &BootstrapOptions,
) -> Result<SobolIndices, SensitivityError> {
    opts.check()?;
    let d = layout.d;
    let step = layout.step();
    if y.is_empty() || y.len() % step != 0 {
        return Err(SensitivityError::LengthMismatch {
            output: output.to_string(),
            got: y.len(),
            expected: format!("a positive multiple of {step} (rows per base point, D = {d})"),
        });
    }
    let n = y.len() / step;
    let kept: Vec<usize> = (0..n)
        .filter(|&j| y[j * step..(j + 1) * step].iter().all(|v| v.is_finite()))
        .collect();
    let m = kept.len();
    if m == 0 {
        return Err(SensitivityError::NoValidSamples { output: output.to_string(), n });
    }
    // Standardise over all rows of the used blocks (SALib: (Y - Y.mean()) / Y.std()).
    let rows = (m * step) as f64;
    let mean = kept.iter().map(|&j| y[j * step..(j + 1) * step].iter().sum::<f64>()).sum::<f64>()
        / rows;
    let var = kept
        .iter()
        .map(|&j| y[j * step..(j + 1) * step].iter().map(|v| (v - mean) * (v - mean)).sum::<f64>())
        .sum::<f64>()
        / rows;
    let sd = var.sqrt();
    let np = if layout.second_order { d * (d - 1) / 2 } else { 0 };
    let pair_list: Vec<(usize, usize)> = if layout.second_order {
        (0..d).flat_map(|i| (i + 1..d).map(move |j| (i, j))).collect()
    } else {
        Vec::new()
    };
    if !(sd > 0.0) || !sd.is_finite() {
        let z = Estimate::exact(0.0);
        return Ok(SobolIndices {
            output: output.to_string(),
            n,
            n_used: m,
            constant: true,
            s1: vec![z; d],
            st: vec![z; d],
            s2: pair_list.iter().map(|&(i, j)| PairEstimate { i, j, estimate: z }).collect(),
        });
    }
    let s = |v: f64| (v - mean) / sd;
    let mut data = SaltelliData {
        d,
        second: layout.second_order,
        a: Vec::with_capacity(m),
        b: Vec::with_capacity(m),
        ab: Vec::with_capacity(m * d),
        ba: Vec::with_capacity(if layout.second_order { m * d } else { 0 }),
    };
    for &j in &kept {
        let blk = &y[j * step..(j + 1) * step];
        data.a.push(s(blk[layout.a()]));
        data.b.push(s(blk[layout.b()]));
        data.ab.extend((0..d).map(|i| s(blk[layout.ab(i)])));
        if layout.second_order {
            data.ba.extend((0..d).map(|i| s(blk[layout.ba(i)])));
        }
    }
    let point = data.estimate(m, |k| k);
    let (s1, st, s2);
    if layout.replicates >= 2 {
        // Randomized QMC: the estimators on each replicate's used base points (standardised
        // as the whole, V recomputed per replicate), their spread over the R replicates.
        let reps: Vec<Raw> = (0..layout.replicates)
            .into_par_iter()
            .filter_map(|r| {
                let idx: Vec<usize> = (0..m).filter(|&k| layout.replicate(kept[k]) == r).collect();
                (!idx.is_empty()).then(|| data.estimate(idx.len(), |k| idx[k]))
            })
            .collect();
        let collect = |value: f64, pick: &dyn Fn(&Raw) -> f64| {
            let v: Vec<f64> = reps.iter().map(pick).collect();
            Estimate::from_replicates(value, &v, opts)
        };
        s1 = (0..d).map(|i| collect(point.s1[i], &|r| r.s1[i])).collect();
        st = (0..d).map(|i| collect(point.st[i], &|r| r.st[i])).collect();
        s2 = (0..np)
            .map(|p| PairEstimate { i: pair_list[p].0, j: pair_list[p].1, estimate: collect(point.s2[p], &|r| r.s2[p]) })
            .collect();
    } else {
        let boots: Vec<Raw> = (0..opts.resamples as u64)
            .into_par_iter()
            .map(|b| {
                let idx = resample_indices(&mut stream(opts.seed, TAG_SOBOL_BOOT, b), m);
                data.estimate(m, |k| idx[k])
            })
            .collect();
        let collect = |value: f64, pick: &dyn Fn(&Raw) -> f64| {
            let mut bs: Vec<f64> = boots.iter().map(pick).collect();
            Estimate::from_boot(value, &mut bs, opts)
        };
        s1 = (0..d).map(|i| collect(point.s1[i], &|r| r.s1[i])).collect();
        st = (0..d).map(|i| collect(point.st[i], &|r| r.st[i])).collect();
        s2 = (0..np)
            .map(|p| PairEstimate { i: pair_list[p].0, j: pair_list[p].1, estimate: collect(point.s2[p], &|r| r.s2[p]) })
            .collect();
    }
    Ok(SobolIndices { output: output.to_string(), n, n_used: m, constant: false, s1, st, s2 })
}

/// Sobol' indices from the prefixes of N/8, N/4, N/2 and N base points (those with at least
/// one base point), smallest first — valid because the design is prefix-stable and every
/// power-of-two prefix of a Sobol' sequence is itself a net.
pub fn sobol_convergence(
    output: &str,
    layout: SaltelliLayout,
    y: &[f64],
    opts: &BootstrapOptions,
) -> Result<Vec<SobolIndices>, SensitivityError> {
    let step = layout.step();
    if y.is_empty() || y.len() % step != 0 {
        return Err(SensitivityError::LengthMismatch {
            output: output.to_string(),
            got: y.len(),
            expected: format!("a positive multiple of {step} (rows per base point)"),
        });
    }
    let n = y.len() / step;
    let mut sizes: Vec<usize> = [n / 8, n / 4, n / 2, n].into_iter().filter(|&k| k > 0).collect();
    sizes.dedup();
    sizes.iter().map(|&k| sobol_indices(output, layout, &y[..k * step], opts)).collect()
}

// ---------------------------------------------------------------------------------------------
// Morris
// ---------------------------------------------------------------------------------------------

/// Morris statistics of one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MorrisIndices {
    /// The output's name.
    pub output: String,
    /// Trajectories in the analysed rows.
    pub r: usize,
    /// Trajectories used (all rows finite).
    pub r_used: usize,
    /// μ: mean elementary effect per factor.
    pub mu: Vec<f64>,
    /// μ*: mean absolute elementary effect per factor, with bootstrap interval over
    /// trajectories (`conf` is SALib's `mu_star_conf`).
    pub mu_star: Vec<Estimate>,
    /// σ: standard deviation (ddof 1) of the elementary effects (NaN with one trajectory).
    pub sigma: Vec<f64>,
}

impl MorrisIndices {
    /// Trajectories dropped for failed rows.
    pub fn r_dropped(&self) -> usize {
        self.r - self.r_used
    }
}

/// Morris μ, μ*, σ of one output (SALib's `morris.analyze`, unscaled): the elementary
/// effect of factor i in a trajectory is (y_high − y_low) / Δ, where y_high is the output at
/// the point where x_i is larger and Δ = p/(2(p−1)) is in unit-cube units. `y` covers the
/// first `r' ≤ r` whole trajectories of `design`, in `run_id` order.
pub fn morris_indices(
    output: &str,
    design: &MorrisDesign,
    y: &[f64],
    opts: &BootstrapOptions,
) -> Result<MorrisIndices, SensitivityError> {
    opts.check()?;
    let d = design.dims();
    let w = d + 1;
    if y.is_empty() || y.len() % w != 0 || y.len() as u64 > design.len() {
        return Err(SensitivityError::LengthMismatch {
            output: output.to_string(),
            got: y.len(),
            expected: format!(
                "a positive multiple of {w} (rows per trajectory), at most {}",
                design.len()
            ),
        });
    }
    let r = y.len() / w;
    let delta = design.delta();
    // ee[t * d + i] for used trajectories t.
    let mut ee = Vec::with_capacity(r * d);
    for t in 0..r {
        let yt = &y[t * w..(t + 1) * w];
        if !yt.iter().all(|v| v.is_finite()) {
            continue;
        }
        let traj = design.trajectory(t as u64);
        let mut row = vec![0.0; d];
        for s in 1..w {
            let i = traj.order[s - 1];
            let diff = yt[s] - yt[s - 1];
            row[i] = if traj.up[i] { diff } else { -diff } / delta;
        }
        ee.extend(row);
    }
    let m = ee.len() / d;
    if m == 0 {
        return Err(SensitivityError::NoValidSamples { output: output.to_string(), n: r });
    }
    let mf = m as f64;
    let mu: Vec<f64> = (0..d).map(|i| (0..m).map(|t| ee[t * d + i]).sum::<f64>() / mf).collect();
    let sigma: Vec<f64> = (0..d)
        .map(|i| {
            if m < 2 {
                return f64::NAN;
            }
            (0..m).map(|t| (ee[t * d + i] - mu[i]).powi(2)).sum::<f64>() / (mf - 1.0)
        })
        .map(f64::sqrt)
        .collect();
    let mu_star_of = |idx: &dyn Fn(usize) -> usize| -> Vec<f64> {
        (0..d).map(|i| (0..m).map(|k| ee[idx(k) * d + i].abs()).sum::<f64>() / mf).collect()
    };
    let point = mu_star_of(&|k| k);
    let boots: Vec<Vec<f64>> = (0..opts.resamples as u64)
        .into_par_iter()
        .map(|b| {
            let idx = resample_indices(&mut stream(opts.seed, TAG_MORRIS_BOOT, b), m);
            mu_star_of(&|k| idx[k])
        })
        .collect();
    let mu_star = (0..d)
        .map(|i| {
            let mut bs: Vec<f64> = boots.iter().map(|v| v[i]).collect();
            Estimate::from_boot(point[i], &mut bs, opts)
        })
        .collect();
    Ok(MorrisIndices { output: output.to_string(), r, r_used: m, mu, mu_star, sigma })
}

// ---------------------------------------------------------------------------------------------
// Local
// ---------------------------------------------------------------------------------------------

/// Local derivatives of one output at the base point of a [`LocalDesign`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalSensitivity {
    /// The output's name.
    pub output: String,
    /// The output at the base point.
    pub y0: f64,
    /// ∂y/∂θ_i by central differences, (y₊ − y₋)/(θ₊ − θ₋); NaN where a perturbed run failed.
    pub derivative: Vec<f64>,
    /// Elasticity ∂ln y/∂ln θ_i = (θ_i / y0) ∂y/∂θ_i; NaN where a perturbed run failed or
    /// y0 = 0. The (θ/y) dy/dθ form stays defined for negative outputs and factors.
    pub elasticity: Vec<f64>,
    /// Factors whose −step or +step run failed.
    pub n_failed: usize,
}

/// Central-difference derivatives and elasticities of one output from the 1 + 2D rows of
/// `design` (`y` in `run_id` order). Second-order accurate: the error is O(h²) plus noise
/// / h (see [`super::DEFAULT_LOCAL_STEP`]).
pub fn local_elasticities(
    output: &str,
    design: &LocalDesign,
    y: &[f64],
) -> Result<LocalSensitivity, SensitivityError> {
    if y.len() as u64 != design.len() {
        return Err(SensitivityError::LengthMismatch {
            output: output.to_string(),
            got: y.len(),
            expected: format!("{} (1 + 2D rows)", design.len()),
        });
    }
    let y0 = y[0];
    if !y0.is_finite() {
        return Err(SensitivityError::NoValidSamples { output: output.to_string(), n: 1 });
    }
    use super::design::Side;
    let mut n_failed = 0;
    let mut derivative = Vec::with_capacity(design.dims());
    let mut elasticity = Vec::with_capacity(design.dims());
    for i in 0..design.dims() {
        let (ym, yp) = (y[1 + 2 * i], y[2 + 2 * i]);
        if !(ym.is_finite() && yp.is_finite()) {
            n_failed += 1;
            derivative.push(f64::NAN);
            elasticity.push(f64::NAN);
            continue;
        }
        // Divide by the step actually taken (θ(1±h) rounded), not by 2hθ.
        let dtheta = design.value(i, Side::Plus) - design.value(i, Side::Minus);
        let g = (yp - ym) / dtheta;
        derivative.push(g);
        elasticity.push(if y0 == 0.0 { f64::NAN } else { g * design.base()[i] / y0 });
    }
    Ok(LocalSensitivity { output: output.to_string(), y0, derivative, elasticity, n_failed })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_like_numpy() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&x, 0.0), 1.0);
        assert_eq!(quantile_sorted(&x, 1.0), 4.0);
        assert_eq!(quantile_sorted(&x, 0.5), 2.5);
        assert!((quantile_sorted(&x, 0.025) - 1.075).abs() < 1e-15);
    }

    #[test]
    fn local_on_power_law() {
        // y = 3 θ0^2 θ1^-0.5: elasticities 2 and -0.5, to O(h²).
        let des = LocalDesign::new(vec!["a".into(), "b".into()], vec![2.0, 5.0], 2e-3).unwrap();
        let y: Vec<f64> = (0..des.len())
            .map(|id| {
                let v = des.row(id).unwrap().values;
                3.0 * v[0].powi(2) * v[1].powf(-0.5)
            })
            .collect();
        let r = local_elasticities("y", &des, &y).unwrap();
        assert!((r.elasticity[0] - 2.0).abs() < 1e-9, "{:?}", r.elasticity);
        assert!((r.elasticity[1] + 0.5).abs() < 1e-5, "{:?}", r.elasticity);
        let mut y2 = y.clone();
        y2[3] = f64::NAN;
        let r = local_elasticities("y", &des, &y2).unwrap();
        assert_eq!(r.n_failed, 1);
        assert!(r.elasticity[1].is_nan() && r.elasticity[0].is_finite());
        y2[0] = f64::NAN;
        assert!(local_elasticities("p_max", &des, &y2).unwrap_err().to_string().contains("p_max"));
    }
}
