//! Sobol' first-, total- and second-order indices of a Saltelli design (SALib's
//! `analyze.sobol`), with replicate or bootstrap intervals and convergence prefixes.

use rayon::prelude::*;
use serde::Serialize;

use super::{resample_indices, BootstrapOptions, Estimate};
use crate::rng::stream;
use crate::sample::SaltelliLayout;
use crate::SensitivityError;

const TAG_SOBOL_BOOT: u64 = 0xB007_5081_0000_0001;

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
    /// The output was constant over the used rows (or varied only at rounding level,
    /// [`crate::ROUNDING_SD`]): every index is reported as 0 (SALib would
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
    // Constant, or varying only at rounding level (crate::ROUNDING_SD): nothing to apportion.
    if crate::is_constant(sd, mean) {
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
