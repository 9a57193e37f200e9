#!/bin/bash
# Lay out the reproduction campaign in $CAMPAIGN (default /work/campaign) from this repository alone, e.g. on a
# new machine: the frozen code clones, the worker script, and a queue of every planned run whose outputs are not
# yet in results/ (a run that was in progress on a lost machine starts again from generation 0).
# Existing clones, queue and run directories are left as they are. Then start the workers (see README.md).
set -euo pipefail
REPO=$(cd "$(dirname "$0")/../.." && pwd)
CAMPAIGN=${CAMPAIGN:-/work/campaign}
mkdir -p "$CAMPAIGN/logs" "$CAMPAIGN/cache/references"
clone() {  # DIR COMMIT
  if [ ! -d "$CAMPAIGN/$1/.git" ]; then
    git clone -q "$REPO" "$CAMPAIGN/$1"
    git -C "$CAMPAIGN/$1" checkout -q "$2"
    echo "cloned $1 at $2"
  fi
}
clone code 9b333ce         # the first 18 FB runs (code_v1_runs.txt)
clone code_v2 bf22a66      # every other evolved run
clone code_baseline b8a84f3  # the gradient-RL baselines
for f in worker.sh code_v1_runs.txt; do  # by rename: a worker running the old script keeps reading its own copy
  cp "$REPO/tools/campaign/$f" "$CAMPAIGN/.$f.new" && mv "$CAMPAIGN/.$f.new" "$CAMPAIGN/$f"
done
if [ ! -s "$CAMPAIGN/queue.txt" ]; then
  "${PY:-$REPO/.venv/bin/python}" "$REPO/tools/campaign/status.py" --campaign "$CAMPAIGN" --remaining > "$CAMPAIGN/queue.txt"
  echo "queue.txt: $(wc -l < "$CAMPAIGN/queue.txt") runs to go"
fi
touch "$CAMPAIGN/queue.lock"
