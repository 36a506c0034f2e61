//! Morris' elementary-effects design: r trajectories of D + 1 points on a p-level grid.

use serde::Serialize;

use super::{out_of_range, Matrix, Row, RowMeta};
use crate::rng::stream;
use crate::SensitivityError;

const TAG_MORRIS: u64 = 0x4D6F_7272_6973_0001;

/// One Morris trajectory in grid terms.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Trajectory {
    /// Base grid level `l_i ∈ {0, …, p/2 − 1}` of each factor; factor i takes levels
    /// `l_i` and `l_i + p/2` (unit values `l/(p−1)`, so the jump is Δ = p/(2(p−1))).
    pub low_level: Vec<u32>,
    /// Whether factor i moves up (starts low) or down (starts high).
    pub up: Vec<bool>,
    /// `order[s]`: the factor moved at step s + 1 (a random permutation).
    pub order: Vec<usize>,
}

/// Morris' elementary-effects design (Morris 1991; SALib's `morris.sample` without the
/// optimised-trajectory selection): `r` trajectories of D + 1 points on the p-level grid
/// {0, 1/(p−1), …, 1}, each factor moving once by Δ = p/(2(p−1)) in a random order and
/// direction. Trajectory t owns rows `t·(D+1) .. (t+1)·(D+1)`; row 0 of a trajectory is its
/// start, row s moves factor `order[s−1]`.
///
/// The starting levels follow SALib (uniform over the lower half of the grid, then the
/// factor takes either that level or the level Δ above it, up or down with equal
/// probability), so the design has SALib's distribution, though not numpy's random draws.
/// Trajectory t depends only on (seed, t): prefix-stable in r.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MorrisDesign {
    d: usize,
    r: u64,
    levels: u32,
    seed: u64,
}

impl MorrisDesign {
    /// `r` trajectories for `d` factors on a `levels`-level grid (even, ≥ 2; SALib's default 4).
    pub fn new(d: usize, r: u64, levels: u32, seed: u64) -> Result<Self, SensitivityError> {
        if d == 0 {
            return Err(SensitivityError::InvalidDesign { reason: "no factors".into() });
        }
        if r == 0 {
            return Err(SensitivityError::InvalidDesign {
                reason: "Morris needs at least one trajectory".into(),
            });
        }
        if levels < 2 || levels % 2 != 0 {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("Morris levels = {levels} must be even and at least 2"),
            });
        }
        if r.checked_mul(d as u64 + 1).is_none() {
            return Err(SensitivityError::InvalidDesign { reason: format!("r = {r} too large") });
        }
        Ok(MorrisDesign { d, r, levels, seed })
    }

    /// Number of factors D.
    pub fn dims(&self) -> usize {
        self.d
    }

    /// Number of trajectories r.
    pub fn trajectories(&self) -> u64 {
        self.r
    }

    /// Grid levels p.
    pub fn levels(&self) -> u32 {
        self.levels
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The jump Δ = p / (2(p − 1)) in unit-cube units.
    pub fn delta(&self) -> f64 {
        self.levels as f64 / (2.0 * (self.levels as f64 - 1.0))
    }

    /// Number of rows r·(D + 1).
    pub fn len(&self) -> u64 {
        self.r * (self.d as u64 + 1)
    }

    /// Never empty; for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Trajectory `t` (t < r is not checked: trajectories continue past r, prefix-stably).
    pub fn trajectory(&self, t: u64) -> Trajectory {
        let d = self.d;
        let mut rng = stream(self.seed, TAG_MORRIS, t);
        let half = (self.levels / 2) as u64;
        let low_level = (0..d).map(|_| rng.below(half) as u32).collect();
        let up = (0..d).map(|_| rng.coin()).collect();
        let mut order: Vec<usize> = (0..d).collect();
        for i in (1..d).rev() {
            let j = rng.below(i as u64 + 1) as usize;
            order.swap(i, j);
        }
        Trajectory { low_level, up, order }
    }

    /// Provenance of row `id`.
    pub fn meta(&self, id: u64) -> Result<RowMeta, SensitivityError> {
        Ok(self.locate(id)?.0)
    }

    fn locate(&self, id: u64) -> Result<(RowMeta, Trajectory), SensitivityError> {
        if id >= self.len() {
            return Err(out_of_range(id, self.len()));
        }
        let w = self.d as u64 + 1;
        let t = id / w;
        let s = (id % w) as usize;
        let traj = self.trajectory(t);
        let factor = if s == 0 { None } else { Some(traj.order[s - 1]) };
        Ok((RowMeta { run_id: id, sample: t, matrix: Matrix::Morris, factor }, traj))
    }

    /// Row `id` into `unit[..D]`; returns its provenance.
    pub fn row_into(&self, id: u64, unit: &mut [f64]) -> Result<RowMeta, SensitivityError> {
        let (meta, traj) = self.locate(id)?;
        let s = (id % (self.d as u64 + 1)) as usize;
        let half = self.levels / 2;
        let top = (self.levels - 1) as f64;
        // moved[i]: factor i's step has happened by row s.
        let mut moved = vec![false; self.d];
        for &i in &traj.order[..s] {
            moved[i] = true;
        }
        for i in 0..self.d {
            let high = moved[i] == traj.up[i];
            let level = traj.low_level[i] + if high { half } else { 0 };
            unit[i] = level as f64 / top;
        }
        Ok(meta)
    }

    /// Row `id`.
    pub fn row(&self, id: u64) -> Result<Row, SensitivityError> {
        let mut unit = vec![0.0; self.d];
        let meta = self.row_into(id, &mut unit)?;
        Ok(Row { meta, unit })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morris_trajectories() {
        let des = MorrisDesign::new(4, 20, 4, 3).unwrap();
        let delta = des.delta();
        assert!((delta - 2.0 / 3.0).abs() < 1e-15);
        for t in 0..20u64 {
            let rows: Vec<Row> = (0..5).map(|s| des.row(t * 5 + s).unwrap()).collect();
            assert_eq!(rows[0].meta.factor, None);
            let mut moved = [false; 4];
            for s in 1..5 {
                let i = rows[s].meta.factor.unwrap();
                assert!(!moved[i]);
                moved[i] = true;
                for k in 0..4 {
                    let dx = rows[s].unit[k] - rows[s - 1].unit[k];
                    if k == i {
                        assert!((dx.abs() - delta).abs() < 1e-15);
                    } else {
                        assert_eq!(dx, 0.0);
                    }
                }
            }
            for r in &rows {
                assert!(r.unit.iter().all(|&u| [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0].contains(&u)));
            }
        }
        assert!(MorrisDesign::new(4, 20, 5, 3).is_err());
    }
}
