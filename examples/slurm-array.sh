#!/bin/bash
# A batch split over a Slurm job array: task K of N runs every N-th job
# (`--shard K/N`) into its own file, and a task that was preempted or hit its
# time limit continues where it stopped when resubmitted (`--resume`: the
# jobs already written are not run again; a torn last line is dropped).
#
#   sbatch --array=1-8 examples/slurm-array.sh examples/batch.json
#   # when every task is done (or after `sbatch --dependency=afterany:JOBID`):
#   examples/merge-shards.sh results/shard-*.jsonl > results/all.jsonl
#
#SBATCH --job-name=impedancegpt-batch
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --requeue
set -euo pipefail
batch=${1:?usage: sbatch --array=1-N slurm-array.sh BATCH.json}
n=${SLURM_ARRAY_TASK_COUNT:?run me as a Slurm array job}
k=${SLURM_ARRAY_TASK_ID:?run me as a Slurm array job}
mkdir -p results
exec impedancegpt batch "$batch" --shard "$k/$n" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --out "results/shard-$k-of-$n.jsonl" --resume
