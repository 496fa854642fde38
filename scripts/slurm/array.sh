#!/bin/bash
# One task of a SLURM job array over a sharded biped grid (basin, atlas or sweep).
#
#   sbatch --array=1-N [--cpus-per-task=C] scripts/slurm/array.sh N OUT biped-args...
#
# Task K of the array runs `biped biped-args... --shard K/N --out OUT/shardK`, with as many
# worker threads as SLURM gives the task (--cpus-per-task). N is passed explicitly, not read
# from the array's size, so that a single failed task can be re-run on its own:
#
#   sbatch --array=3 scripts/slurm/array.sh N OUT biped-args... --resume
#
# When every task is done: `biped merge OUT/shard* --out OUT/all` gives, byte for byte, what
# the unsharded command writes. BIPED names the binary (default: `biped` on PATH).
#SBATCH --job-name=biped-grid
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
if [ $# -lt 3 ]; then
    echo "usage: sbatch --array=1-N $0 N OUT biped-args..." >&2
    exit 2
fi
n=$1
out=$2
shift 2
k=${SLURM_ARRAY_TASK_ID:?not inside a SLURM job array}
mkdir -p "$out"
exec "${BIPED:-biped}" "$@" --threads "${SLURM_CPUS_PER_TASK:-1}" --shard "$k/$n" --out "$out/shard$k"
