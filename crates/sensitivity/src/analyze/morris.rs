//! Morris μ, μ*, σ of the elementary effects (SALib's `analyze.morris`), μ* with a bootstrap
//! interval over trajectories.

use rayon::prelude::*;
use serde::Serialize;

use super::{resample_indices, BootstrapOptions, Estimate};
use crate::rng::stream;
use crate::sample::MorrisDesign;
use crate::SensitivityError;

const TAG_MORRIS_BOOT: u64 = 0xB007_3022_0000_0002;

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
