#!/bin/bash
# Queues a touchdown study on Slurm: a job array of SHARDS tasks, then the
# merge as a job that starts when every task has succeeded.
#
#   deploy/slurm/submit.sh STUDY OUT SHARDS [extra sbatch options...]
#   deploy/slurm/submit.sh configs/studies/support-stiffness-damping.toml /shared/support 40 --partition=short
#
# Prints the two job ids. If some tasks fail (a node lost, a time limit),
# the merge job stays pending with reason DependencyNeverSatisfied: cancel
# it, resubmit the failed tasks with --array=LIST (they resume), and queue
# study-merge.sbatch again.

set -euo pipefail
if [ $# -lt 3 ]; then
    echo "usage: $0 STUDY OUT SHARDS [sbatch options...]" >&2
    exit 2
fi
shards=$3
case $shards in '' | *[!0-9]* | 0) echo "$0: SHARDS must be a whole number >= 1, got $shards" >&2; exit 2 ;; esac
# Absolute paths: the tasks may start in another directory.
study=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
mkdir -p "$2"
out=$(cd "$2" && pwd)
shift 3
here=$(cd "$(dirname "$0")" && pwd)
array=$(sbatch --parsable "$@" --array="0-$((shards - 1))" \
    --export="ALL,STUDY=$study,OUT=$out,SHARDS=$shards" "$here/study-array.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable "$@" --dependency="afterok:$array" \
    --export="ALL,OUT=$out,SHARDS=$shards" "$here/study-merge.sbatch")
echo "study array job $array ($shards shards), merge job ${merge%%;*}"
