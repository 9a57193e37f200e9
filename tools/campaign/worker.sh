#!/bin/bash
# One campaign worker: pops the next line of $CAMPAIGN/queue.txt (under flock) and runs it to its end from a
# frozen code clone; a killed run is resumed by putting its line back on top (runs resume from checkpoints).
#   "DOMAIN ARCH SEED"            an evolved run (train.py), e.g. "ll cs 3"
#   "baseline DOMAIN ALGO SEED"   a gradient-RL baseline (baseline.py, clone code_baseline/)
# Evolved lines listed in code_v1_runs.txt run from code/ (9b333ce, the torch network); every other evolved
# line from code_v2/ (bf22a66, the fused network kernel, float32-close to torch; same protocol).
# Start two (one per core):  (setsid nohup ./worker.sh 1 >/dev/null 2>&1 </dev/null &); the same with 2
CAMPAIGN=${CAMPAIGN:-/work/campaign}
PY=${PY:-/work/main/.venv/bin/python}
W=$1
while true; do
  line=$(flock "$CAMPAIGN/queue.lock" bash -c "l=\$(head -n1 '$CAMPAIGN/queue.txt'); [ -n \"\$l\" ] && sed -i 1d '$CAMPAIGN/queue.txt'; echo \"\$l\"")
  [ -z "$line" ] && break
  set -- $line
  echo "$(date -u +%FT%TZ) worker $W start $line" >> "$CAMPAIGN/logs/queue.log"
  if [ "$1" = baseline ]; then
    cd "$CAMPAIGN/code_baseline"
    $PY baseline.py -m +domain=$2 algo=$3 seed=$4 hydra.sweep.dir="$CAMPAIGN/baseline_$2" >> "$CAMPAIGN/logs/baseline_$2_w$W.log" 2>&1 < /dev/null
  else
    if grep -qx "$line" "$CAMPAIGN/code_v1_runs.txt"; then cd "$CAMPAIGN/code"; else cd "$CAMPAIGN/code_v2"; fi
    $PY train.py -m +domain=$1 arch=$2 seed=$3 workers=1 hydra.sweep.dir="$CAMPAIGN/$1" >> "$CAMPAIGN/logs/${1}_w$W.log" 2>&1 < /dev/null
  fi
  echo "$(date -u +%FT%TZ) worker $W end $line rc=$? ($(pwd))" >> "$CAMPAIGN/logs/queue.log"
done
