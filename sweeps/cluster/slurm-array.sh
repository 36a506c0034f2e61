#!/usr/bin/env bash
# Run a hydrosweep spec as a Slurm job array: each array task is one shard of the plan and
# writes its own part files into the shared dataset directory.
#
#   sbatch --array=0-15 sweeps/cluster/slurm-array.sh sweeps/design_space.toml /shared/out/design
#
# Any contiguous --array range works (1-16 too): `--shard auto` reads SLURM_ARRAY_TASK_ID,
# SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT. A task that is killed or pre-empted is
# resubmitted alone with the original shard count, e.g. task 5 of --array=0-15:
#   SHARDS=16 sbatch --array=5 sweeps/cluster/slurm-array.sh SPEC OUT
# (--resume skips its completed parts; SHARDS keeps the split of the original array).
#SBATCH --job-name=hydrosweep
#SBATCH --cpus-per-task=8
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=hydrosweep-%A_%a.log
set -euo pipefail
SPEC=${1:?usage: sbatch --array=0-N slurm-array.sh SPEC OUT_DIR}
OUT=${2:?usage: sbatch --array=0-N slurm-array.sh SPEC OUT_DIR}
HYDROSWEEP=${HYDROSWEEP:-hydrosweep}
"$HYDROSWEEP" plan "$SPEC" > /dev/null   # fail fast (exit 2) on a bad spec
exec "$HYDROSWEEP" run "$SPEC" --out "$OUT" --resume --shard auto ${SHARDS:+--shards "$SHARDS"} \
  --threads "${SLURM_CPUS_PER_TASK:-1}"
