#!/bin/bash
# One shard of a touchdown study per task of a Slurm job array.
#
# Submit with submit.sh (which also queues the merge), or by hand:
#   sbatch --array=0-39 --export=ALL,STUDY=/shared/configs/studies/support-stiffness-damping.toml,OUT=/shared/support,SHARDS=40 study-array.sbatch
#
# Task K of the array (SLURM_ARRAY_TASK_ID, 0-based: --array=0-(SHARDS-1))
# runs shard K+1 of SHARDS: `touchdown study run --shard auto/SHARDS` reads
# the index itself. Each shard writes its own folder OUT/shard-I-of-N
# ({shard} in --out); a task that is requeued, or resubmitted alone
# (--array=17), resumes its folder and skips the runs already there.
#
# Environment:
#   STUDY      the study file (a path every node can read; its rig path is
#              relative to it)
#   OUT        a folder on a file system every node shares
#   SHARDS     the number of shards, the size of the whole array
#   TOUCHDOWN  the touchdown binary (default: touchdown on PATH)
#
#SBATCH --job-name=touchdown-study
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
#SBATCH --output=touchdown-study-%A_%a.out
#SBATCH --requeue

set -euo pipefail
: "${STUDY:?set STUDY to the study file}"
: "${OUT:?set OUT to a shared results folder}"
: "${SHARDS:?set SHARDS to the number of shards (the array is 0..SHARDS-1)}"
TOUCHDOWN=${TOUCHDOWN:-touchdown}

exec "$TOUCHDOWN" study run "$STUDY" \
    --out "$OUT/shard-{shard}" \
    --shard "auto/$SHARDS" \
    --threads "${SLURM_CPUS_PER_TASK:-0}" \
    --no-progress
