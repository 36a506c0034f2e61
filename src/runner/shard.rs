//! Shards: which part of a plan this process runs (chunk K belongs to shard K mod N), from
//! `--shard I/N`, or from a scheduler's environment with `--shard auto`.

use crate::error::Error;

/// Which part of the plan this process runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This process's shard, 0-based.
    pub index: usize,
    /// How many shards the plan is cut into.
    pub count: usize,
}

impl Shard {
    /// The whole plan.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether chunk `chunk` belongs to this shard.
    pub fn owns(&self, chunk: usize) -> bool {
        chunk % self.count == self.index
    }
}

impl Shard {
    /// Which shard this process runs, from `--shard` and `--shards` (and the scheduler's variables
    /// for `--shard auto`).
    pub fn from_args(shard: Option<&str>, shards: Option<usize>, env: impl Fn(&str) -> Option<String>) -> Result<Shard, Error> {
        let bad = |m: String| Error::flag("--shard", m);
        let parse = |name: &str, v: &str| v.trim().parse::<usize>().map_err(|_| bad(format!("{name} = {v:?} is not a non-negative integer")));
        match shard {
            None => {
                if shards.is_some() {
                    return Err(Error::flag("--shards", "needs --shard auto"));
                }
                Ok(Shard::ALL)
            }
            Some("auto") => {
                let (index, count) = if let (Some(id), Some(count)) = (env("SLURM_ARRAY_TASK_ID"), env("SLURM_ARRAY_TASK_COUNT")) {
                    // Slurm arrays may start at any index (--array=1-8): count from the minimum.
                    let min = match env("SLURM_ARRAY_TASK_MIN") {
                        Some(m) => parse("SLURM_ARRAY_TASK_MIN", &m)?,
                        None => 0,
                    };
                    let id = parse("SLURM_ARRAY_TASK_ID", &id)?;
                    let index = id.checked_sub(min).ok_or_else(|| bad(format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}")))?;
                    // A resubmitted single task (--array=5) sees a count of 1: --shards N keeps the
                    // original split.
                    (index, shards.unwrap_or(parse("SLURM_ARRAY_TASK_COUNT", &count)?))
                } else if let Some(idx) = env("JOB_COMPLETION_INDEX") {
                    let n = shards.ok_or_else(|| Error::flag("--shards", "JOB_COMPLETION_INDEX is set: give the number of shards with --shards N (the Job's completions)"))?;
                    (parse("JOB_COMPLETION_INDEX", &idx)?, n)
                } else {
                    return Err(bad("auto: neither SLURM_ARRAY_TASK_ID with SLURM_ARRAY_TASK_COUNT nor JOB_COMPLETION_INDEX is set".into()));
                };
                if count == 0 || index >= count {
                    return Err(bad(format!("auto: shard index {index} is outside the allowed range [0, {count})")));
                }
                Ok(Shard { index, count })
            }
            Some(text) => {
                if shards.is_some() {
                    return Err(Error::flag("--shards", "only goes with --shard auto"));
                }
                let (i, n) = text.split_once('/').ok_or_else(|| bad(format!("expected I/N or auto, got {text:?}")))?;
                let (index, count) = (parse("I", i)?, parse("N", n)?);
                if count == 0 || index >= count {
                    return Err(bad(format!("{text}: I must be in [0, N) and N ≥ 1")));
                }
                Ok(Shard { index, count })
            }
        }
    }
}
