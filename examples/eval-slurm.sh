#!/bin/bash
# girth eval on Slurm: an array job runs the n slices of the frame list (SLURM_ARRAY_TASK_ID is
# the slice i of `--shard i/n`, so the array is 0..n-1), and a merge job that depends on the
# whole array combines their JSON into exactly the document one unsharded run writes (timings
# aside).
#
#   bash examples/eval-slurm.sh     # on the login node: submits the array, then the merge
#
# Adapt: DATA (a CLUBS-layout folder on a shared file system, e.g. made with
# `girth scene generate --scenes 200 --seed 9000 --out $DATA`), OUT, the gripper, and n (the
# --array range and SHARDS must agree). `girth` must be on PATH on the compute nodes.
#SBATCH --job-name=girth-eval
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=girth-eval-%A_%a.log
set -euo pipefail

DATA=${DATA:-$HOME/girth-data/set}
OUT=${OUT:-$HOME/girth-data/results}
GRIPPER=${GRIPPER:-$HOME/girth/grippers/franka_hand.urdf}
SHARDS=${SHARDS:-8}   # keep equal to the --array range above

case "${1:-}" in
merge)
    # The merge step: refuses shards of different configs, a slice twice or a missing slice.
    girth eval merge "$OUT"/shard-*.json --json "$OUT/eval.json" --markdown "$OUT/eval.md"
    cat "$OUT/eval.md"
    ;;
shard)
    girth eval "$DATA" --gripper "$GRIPPER" --validate --ranker girth --seed 9000 \
        --jobs "${SLURM_CPUS_PER_TASK:-2}" \
        --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" \
        --json "$OUT/shard-$SLURM_ARRAY_TASK_ID.json"
    ;;
*)
    # On the login node: submit the array (the #SBATCH lines above), then the merge, to run
    # once every task of the array has succeeded.
    mkdir -p "$OUT"
    export DATA OUT GRIPPER
    array=$(sbatch --parsable "$0" shard)
    # (--wrap: a job of its own, not a task of the array the #SBATCH lines ask for.)
    sbatch --dependency=afterok:"${array%%;*}" --job-name=girth-eval-merge \
        --cpus-per-task=1 --mem=1G --time=00:10:00 --output=girth-eval-merge-%j.log \
        --wrap "bash $(realpath "$0") merge"
    echo "submitted array $array and its merge"
    ;;
esac
