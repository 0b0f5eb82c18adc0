#!/bin/bash
# Merge the outputs of `batch --shard K/N` back into the batch's job order:
# every line records its job's index in the batch file (`run.job`).
#
#   examples/merge-shards.sh shard-*.jsonl > all.jsonl
set -euo pipefail
if command -v jq >/dev/null; then
  cat "$@" | jq -s -c 'sort_by(.run.job) | .[]'
else
  python3 -c '
import json, sys
lines = [json.loads(l) for f in sys.argv[1:] for l in open(f) if l.strip()]
for v in sorted(lines, key=lambda v: v["run"]["job"]):
    print(json.dumps(v, ensure_ascii=False, separators=(",", ":")))
' "$@"
fi
