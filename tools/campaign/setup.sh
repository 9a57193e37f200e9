#!/bin/bash
# Lay out the campaign in $CAMPAIGN from this repository alone, e.g. on a new machine: the frozen code clone at
# the commit in code_commit.txt (with its own environment, `make install`), the worker script, and a queue of
# every planned run whose outputs are not yet in results/ (a run that was in progress on a lost machine starts
# again from generation 0). An existing clone, queue and run directories are left as they are. Then start the
# workers (see README.md).
set -euo pipefail
: "${CAMPAIGN:?set CAMPAIGN to the campaign directory, e.g. CAMPAIGN=\$HOME/cskill-campaign}"
REPO=$(cd "$(dirname "$0")/../.." && pwd)
PLAN_NAME=${CAMPAIGN_PLAN:-}  # another campaign: plan_NAME.txt with its code at code_commit_NAME.txt
COMMIT=$(grep -v '^#' "$REPO/tools/campaign/code_commit${PLAN_NAME:+_$PLAN_NAME}.txt" | head -n1)
mkdir -p "$CAMPAIGN/logs" "$CAMPAIGN/cache/references"
if [ ! -d "$CAMPAIGN/code/.git" ]; then
  git clone -q "$REPO" "$CAMPAIGN/code"
  git -C "$CAMPAIGN/code" checkout -q "$COMMIT"
  echo "cloned code at $COMMIT"
fi
[ "$(git -C "$CAMPAIGN/code" rev-parse HEAD)" = "$(git -C "$REPO" rev-parse "$COMMIT")" ] || {
  echo "setup.sh: $CAMPAIGN/code is not at $COMMIT (code_commit.txt): a campaign runs one code" >&2; exit 1; }
make -C "$CAMPAIGN/code" install > "$CAMPAIGN/logs/install.log" 2>&1
cp "$REPO/tools/campaign/worker.sh" "$CAMPAIGN/.worker.sh.new" && mv "$CAMPAIGN/.worker.sh.new" "$CAMPAIGN/worker.sh"
if [ ! -s "$CAMPAIGN/queue.txt" ]; then
  "${PY:-$CAMPAIGN/code/.venv/bin/python}" "$REPO/tools/campaign/status.py" --campaign "$CAMPAIGN" --plan "$PLAN_NAME" --remaining \
    > "$CAMPAIGN/queue.txt"
  echo "queue.txt: $(wc -l < "$CAMPAIGN/queue.txt") runs to go"
fi
touch "$CAMPAIGN/queue.lock"
