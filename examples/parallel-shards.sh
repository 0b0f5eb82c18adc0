#!/bin/bash
# A batch split into N shards with GNU parallel (on one machine, or over
# several with `parallel -S host1,host2 ...` and a shared file system), then
# merged back into job order. Rerunning it resumes every shard (`--resume`).
#
#   examples/parallel-shards.sh examples/batch.json 4 > all.jsonl
set -euo pipefail
batch=${1:?usage: parallel-shards.sh BATCH.json N > merged.jsonl}
n=${2:-4}
out=${OUT_DIR:-shards}
mkdir -p "$out"
# Each shard gets one core; `|| true`: a shard with a failed job exits 1,
# and its line says why (the merge keeps it).
seq 1 "$n" | parallel --line-buffer \
  "impedancegpt batch '$batch' --shard {}/$n --jobs 1 --out '$out/shard-{}-of-$n.jsonl' --resume -q" || true
"$(dirname "$0")/merge-shards.sh" "$out"/shard-*-of-"$n".jsonl
