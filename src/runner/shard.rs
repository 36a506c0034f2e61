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
    ///
    /// Under Slurm the shard index is always `SLURM_ARRAY_TASK_ID`, so a task keeps its shard when it
    /// is resubmitted alone (a singleton array `--array=2` has ID = MIN = MAX = 2, COUNT = 1):
    /// - with `--shards N` the original array was `--array=0-(N-1)`; every task ID of this array
    ///   (up to `SLURM_ARRAY_TASK_MAX`) must be below N;
    /// - without `--shards` the array must be exactly `0..COUNT-1` with COUNT >= 2 (MIN = 0,
    ///   MAX = COUNT-1) and N is COUNT; any other array (one starting at 1, a one-task array as a
    ///   resubmission is, a subset, a step) is refused: it cannot tell the original split.
    ///
    /// Under a Kubernetes Indexed Job the index is `JOB_COMPLETION_INDEX` and `--shards N` is
    /// required. Both schedulers' variables at once is refused. Every refusal is a flag error (exit 2).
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
                if shards == Some(0) {
                    return Err(Error::flag("--shards", "0 is outside the allowed range [1, inf)"));
                }
                let slurm = env("SLURM_ARRAY_TASK_ID");
                let k8s = env("JOB_COMPLETION_INDEX");
                let (index, count) = match (slurm, k8s) {
                    (Some(_), Some(_)) => {
                        return Err(bad("auto: both SLURM_ARRAY_TASK_ID (Slurm) and JOB_COMPLETION_INDEX (Kubernetes) are set; \
                             unset one, or give the shard as --shard I/N"
                            .into()))
                    }
                    (Some(id), None) => {
                        let id = parse("SLURM_ARRAY_TASK_ID", &id)?;
                        let var = |name: &str| env(name).map(|v| parse(name, &v)).transpose();
                        let (min, max, n) = (var("SLURM_ARRAY_TASK_MIN")?, var("SLURM_ARRAY_TASK_MAX")?, var("SLURM_ARRAY_TASK_COUNT")?);
                        match shards {
                            // The original array was 0..N-1 and this task is (a resubmission of) one of it.
                            Some(n_shards) => {
                                let top = max.unwrap_or(id).max(id);
                                if top >= n_shards {
                                    return Err(bad(format!(
                                        "auto: with --shards {n_shards} the array task IDs are the shard indices 0..{}, \
                                         but this array has task ID {top}; submit the array as --array=0-{} \
                                         (and a resubmitted task with its original ID)",
                                        n_shards - 1,
                                        n_shards - 1
                                    )));
                                }
                                (id, n_shards)
                            }
                            None => match (min, max, n) {
                                (Some(0), Some(max), Some(n)) if n >= 2 && max == n - 1 => (id, n),
                                (Some(min), Some(max), Some(n)) => {
                                    let what = if n == 1 {
                                        format!("this is a one-task array (--array={id}), as a resubmitted task is")
                                    } else {
                                        format!("this array has task IDs {min}..{max} ({n} tasks), not 0..{}", n - 1)
                                    };
                                    return Err(Error::flag(
                                        "--shards",
                                        format!(
                                            "--shard auto under Slurm takes N from an array 0..N-1 (N >= 2) or from --shards N; {what}. \
                                             Submit --array=0-(N-1); a task resubmitted alone keeps its original ID and needs \
                                             the original shard count: --shards N (SHARDS=N for sweeps/cluster/slurm-array.sh)"
                                        ),
                                    ));
                                }
                                _ => {
                                    return Err(Error::flag(
                                        "--shards",
                                        "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_MIN, _MAX or _COUNT is not: give the shard count with --shards N",
                                    ))
                                }
                            },
                        }
                    }
                    (None, Some(idx)) => {
                        let n = shards.ok_or_else(|| Error::flag("--shards", "JOB_COMPLETION_INDEX is set: give the number of shards with --shards N (the Job's completions)"))?;
                        let index = parse("JOB_COMPLETION_INDEX", &idx)?;
                        if index >= n {
                            return Err(bad(format!(
                                "auto: JOB_COMPLETION_INDEX {index} is not below --shards {n}; --shards must equal the Job's completions"
                            )));
                        }
                        (index, n)
                    }
                    (None, None) => {
                        return Err(bad("auto: neither SLURM_ARRAY_TASK_ID (a Slurm array task) nor JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set".into()));
                    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn env_of<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn a_resubmitted_singleton_array_task_keeps_its_shard() {
        // The exact environment Slurm gives `sbatch --array=2`.
        let single = [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "2"), ("SLURM_ARRAY_TASK_MAX", "2"), ("SLURM_ARRAY_TASK_COUNT", "1")];
        assert_eq!(Shard::from_args(Some("auto"), Some(4), env_of(&single)).unwrap(), Shard { index: 2, count: 4 });
        // Without the original count it cannot know the split: refused as a flag error (exit 2).
        let e = Shard::from_args(Some("auto"), None, env_of(&single)).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
        // A full array 0..3 needs no --shards.
        let full = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(Shard::from_args(Some("auto"), None, env_of(&full)).unwrap(), Shard { index: 3, count: 4 });
        // A task ID beyond --shards is refused.
        assert_eq!(Shard::from_args(Some("auto"), Some(2), env_of(&full)).unwrap_err().exit_code(), 2);
    }
}
