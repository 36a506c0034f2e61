#!/usr/bin/env bash
# Run a hydrosweep spec as a Slurm job array: each array task is one shard of the plan and
# writes its own part files into the shared dataset directory.
#
#   sbatch --array=0-15 sweeps/cluster/slurm-array.sh sweeps/design_space.toml /shared/out/design
#
# The array must be 0..N-1 (--array=0-15 for 16 shards): the shard index is the task ID itself
# (SLURM_ARRAY_TASK_ID), and N is the array's SLURM_ARRAY_TASK_COUNT. Any other array (--array=1-16,
# a step) is refused with exit 2 before anything is written. A task that is killed, cancelled or
# pre-empted is resubmitted alone with its original ID and the original shard count, e.g. task 5
# of --array=0-15:
#   SHARDS=16 sbatch --array=5 sweeps/cluster/slurm-array.sh SPEC OUT
# (several at once: SHARDS=16 sbatch --array=5,9 ...). With SHARDS=N every task ID must be below
# N; without it, a one-task array is refused (it cannot tell the split). --resume skips the
# task's completed parts. See sweeps/cluster/README.md; scripts/test-slurm tests exactly this.
#SBATCH --job-name=hydrosweep
#SBATCH --cpus-per-task=8
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=hydrosweep-%A_%a.log
set -euo pipefail
SPEC=${1:?usage: sbatch --array=0-N slurm-array.sh SPEC OUT_DIR}
OUT=${2:?usage: sbatch --array=0-N slurm-array.sh SPEC OUT_DIR}
HYDROSWEEP=${HYDROSWEEP:-hydrosweep}
echo "slurm-array.sh: task ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID:-?} of array ${SLURM_ARRAY_TASK_MIN:-?}-${SLURM_ARRAY_TASK_MAX:-?} (${SLURM_ARRAY_TASK_COUNT:-?} tasks), SHARDS=${SHARDS:-unset}, on $(hostname)"
# Fail fast (exit 2) on a bad spec, before anything is written.
rc=0
"$HYDROSWEEP" plan "$SPEC" > /dev/null || rc=$?
if [ "$rc" != 0 ]; then
  echo "slurm-array.sh: hydrosweep plan $SPEC failed (exit $rc); nothing was run" >&2
  exit "$rc"
fi
exec "$HYDROSWEEP" run "$SPEC" --out "$OUT" --resume --shard auto ${SHARDS:+--shards "$SHARDS"} \
  --threads "${SLURM_CPUS_PER_TASK:-1}"
