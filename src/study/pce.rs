//! The experimental design of `[sensitivity] method = "pce"`: the first `n` points of a
//! scrambled Sobol' sequence of dimension D (one coordinate per factor), any `n`, mapped
//! through each factor's inverse CDF. Each run is one independent base point of the factor
//! distribution: `sa_sample = run_id`, `sa_matrix = "A"`, `sa_factor` null. The points are a
//! sample of the factor distributions (so `analyze` uses all of them for the output's
//! distribution) and the regression points of the polynomial chaos expansion.
//!
//! With R = `replicates` (default 8, as for Sobol'), run j is point ⌊j/R⌋ of replicate j mod R,
//! replicate r scrambled with [`replicate_seed`]`(seed, r)` (r = 0: `seed` itself): R
//! independent randomized-QMC samples, whose spread gives the distribution's intervals.
//!
//! Prefix-stable: the sequences do not depend on `n`, so the runs of n points are the first n
//! runs of any larger n with the same seed and R.

use crate::sensitivity::{replicate_seed, Matrix, RowMeta, SensitivityError, SobolSequence};

/// `n` scrambled Sobol' points in (0, 1)^D, interleaved over R replicates.
#[derive(Debug, Clone)]
pub struct PceSample {
    n: u64,
    seed: u64,
    seqs: Vec<SobolSequence>,
}

impl PceSample {
    /// `n ≥ 1` points for `d` factors.
    pub fn new(d: usize, n: u64, seed: u64) -> Result<Self, SensitivityError> {
        Self::with_replicates(d, n, seed, 1)
    }

    /// `n` points over `replicates` independently scrambled sequences (a power of two ≤ n).
    pub fn with_replicates(d: usize, n: u64, seed: u64, replicates: u64) -> Result<Self, SensitivityError> {
        if !replicates.is_power_of_two() || replicates > n.max(1) {
            return Err(SensitivityError::InvalidDesign { reason: format!("PCE replicates = {replicates} must be a power of two no larger than n = {n}") });
        }
        if d == 0 {
            return Err(SensitivityError::InvalidDesign { reason: "no factors".into() });
        }
        if n == 0 {
            return Err(SensitivityError::InvalidDesign { reason: "n = 0 points".into() });
        }
        let seqs = (0..replicates).map(|r| SobolSequence::new(d, replicate_seed(seed, r))).collect::<Result<Vec<_>, _>>()?;
        Ok(PceSample { n, seed, seqs })
    }

    /// Replicates R.
    pub fn replicates(&self) -> u64 {
        self.seqs.len() as u64
    }

    /// The replicate of run `id`: `id mod R`.
    pub fn replicate(&self, id: u64) -> usize {
        (id % self.replicates()) as usize
    }

    /// Points (= runs).
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The scrambling seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Factors D.
    pub fn dims(&self) -> usize {
        self.seqs[0].dims()
    }

    /// The unit-cube point of run `id` into `out[..D]`.
    pub fn row_into(&self, id: u64, out: &mut [f64]) -> Result<RowMeta, SensitivityError> {
        let meta = self.meta(id)?;
        let r = self.replicates();
        self.seqs[(id % r) as usize].point(id / r, out);
        Ok(meta)
    }

    /// The provenance of run `id`: base point `id` of matrix A.
    pub fn meta(&self, id: u64) -> Result<RowMeta, SensitivityError> {
        if id >= self.n {
            return Err(SensitivityError::RowOutOfRange { id, len: self.n });
        }
        Ok(RowMeta { run_id: id, sample: id, matrix: Matrix::A, factor: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_the_sobol_prefix_and_stratified() {
        let s = PceSample::new(2, 64, 5).unwrap();
        let seq = SobolSequence::new(2, 5).unwrap();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let mut cells = [0u32; 64];
        for id in 0..64 {
            s.row_into(id, &mut a).unwrap();
            seq.point(id, &mut b);
            assert_eq!(a, b);
            // a (0, 6, 2)-net: one point in each of the 8 x 8 cells.
            cells[(a[0] * 8.0) as usize * 8 + (a[1] * 8.0) as usize] += 1;
            assert_eq!(s.meta(id).unwrap().sample, id);
        }
        assert!(cells.iter().all(|&c| c == 1), "{cells:?}");
        assert!(s.row_into(64, &mut a).is_err());
    }

    #[test]
    fn replicates_interleave_independent_nets_and_stay_prefix_stable() {
        let (n, r) = (200u64, 8u64);
        let s = PceSample::with_replicates(2, n, 5, r).unwrap();
        let small = PceSample::with_replicates(2, 64, 5, r).unwrap();
        let seqs: Vec<SobolSequence> = (0..r).map(|k| SobolSequence::new(2, replicate_seed(5, k)).unwrap()).collect();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        // Per replicate, its first 16 points (runs k, k + 8, ..., k + 120) are a (0, 4, 2)-net.
        let mut cells = vec![[0u32; 16]; r as usize];
        for id in 0..n {
            s.row_into(id, &mut a).unwrap();
            seqs[(id % r) as usize].point(id / r, &mut b);
            assert_eq!(a, b, "run {id}");
            assert_eq!(s.replicate(id), (id % r) as usize);
            if id < 64 {
                small.row_into(id, &mut b).unwrap();
                assert_eq!(a, b, "the 64-point design is the prefix of the 200-point one");
            }
            if id < 16 * r {
                cells[(id % r) as usize][(a[0] * 4.0) as usize * 4 + (a[1] * 4.0) as usize] += 1;
            }
        }
        assert!(cells.iter().all(|c| c.iter().all(|&k| k == 1)), "{cells:?}");
        // Replicate 0 is the spec's seed itself: R = 1 is the single sequence.
        assert_eq!(replicate_seed(5, 0), 5);
        assert!(PceSample::with_replicates(2, 64, 5, 3).is_err() && PceSample::with_replicates(2, 4, 5, 8).is_err());
    }
}
