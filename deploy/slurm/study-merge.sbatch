#!/bin/bash
# Joins the shards of a study (after study-array.sbatch, as a dependent job:
# submit.sh queues it with --dependency=afterok:ARRAY_JOB). The merge fails,
# naming the runs, if any shard's runs are missing or duplicated.
#
# Environment: OUT (the study's shared folder), SHARDS (the number of
# shards), TOUCHDOWN (default: touchdown on PATH). The merged study is in
# OUT/merged (manifest.toml, results.csv), with the figures of
# `touchdown study plot` in OUT/figures.
#
#SBATCH --job-name=touchdown-study-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:20:00
#SBATCH --output=touchdown-study-merge-%j.out

set -euo pipefail
: "${OUT:?set OUT to the shared results folder of the study}"
: "${SHARDS:?set SHARDS to the number of shards}"
TOUCHDOWN=${TOUCHDOWN:-touchdown}

dirs=()
for ((i = 1; i <= SHARDS; i++)); do
    dirs+=("$OUT/shard-$i-of-$SHARDS")
done
"$TOUCHDOWN" study merge "${dirs[@]}" --out "$OUT/merged"
mkdir -p "$OUT/figures"
"$TOUCHDOWN" study plot "$OUT/merged" --out "$OUT/figures/study.png"
