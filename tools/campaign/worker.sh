#!/bin/bash
# One campaign worker: runs the line it was on (running_N.txt) or pops the next line of $CAMPAIGN/queue.txt
# (under flock), and runs it to its end from a frozen code clone. Runs resume from their checkpoints.
#   "DOMAIN ARCH SEED"            an evolved run (train.py), e.g. "ll cs 3"
#   "baseline DOMAIN ALGO SEED"   a gradient-RL baseline (baseline.py, clone code_baseline/)
# Evolved lines listed in code_v1_runs.txt run from code/ (9b333ce, the torch network); every other evolved
# line from code_v2/ (bf22a66, the fused network kernel, float32-close to torch; same protocol).
# A run that ends with 0 is done; one that was interrupted or killed (exit 130, 137, 143: a session's end)
# stays in running_N.txt and this worker stops, so the next worker N resumes it; any other exit is logged,
# the line goes to failed.txt, and the worker goes on with the queue.
# Start two (one per core):  (setsid nohup ./worker.sh 1 >/dev/null 2>&1 </dev/null &); the same with 2
# or one with both cores per run:  (WORKERS=2 setsid nohup ./worker.sh 1 ...): each evolved run then evaluates in 2
# processes (`workers` is a free setting: the same population as workers=1) and ends in about half the time, so
# a run is more likely to finish within one session and less work is lost if the machine is replaced.
CAMPAIGN=${CAMPAIGN:-/work/campaign}
PY=${PY:-/work/main/.venv/bin/python}
WORKERS=${WORKERS:-1}  # evaluation processes per evolved run
W=$1
running="$CAMPAIGN/running_$W.txt"
log() { echo "$(date -u +%FT%TZ) worker $W $*" >> "$CAMPAIGN/logs/queue.log"; }
while true; do
  if [ -s "$running" ]; then
    line=$(cat "$running")
  else
    line=$(flock "$CAMPAIGN/queue.lock" bash -c "l=\$(head -n1 '$CAMPAIGN/queue.txt'); [ -n \"\$l\" ] && sed -i 1d '$CAMPAIGN/queue.txt'; echo \"\$l\"")
    [ -z "$line" ] && break
    echo "$line" > "$running"
  fi
  set -- $line
  log "start $line"
  if [ "$1" = baseline ]; then
    cd "$CAMPAIGN/code_baseline"
    $PY baseline.py -m +domain=$2 algo=$3 seed=$4 hydra.sweep.dir="$CAMPAIGN/baseline_$2" >> "$CAMPAIGN/logs/baseline_$2_w$W.log" 2>&1 < /dev/null
  else
    if grep -qx "$line" "$CAMPAIGN/code_v1_runs.txt"; then cd "$CAMPAIGN/code"; else cd "$CAMPAIGN/code_v2"; fi
    $PY train.py -m +domain=$1 arch=$2 seed=$3 workers=$WORKERS hydra.sweep.dir="$CAMPAIGN/$1" >> "$CAMPAIGN/logs/${1}_w$W.log" 2>&1 < /dev/null
  fi
  rc=$?
  log "end $line rc=$rc ($(pwd))"
  case $rc in
    0) rm -f "$running" ;;
    130|137|143) log "stopped: $line stays in running_$W.txt, to be resumed"; break ;;
    *) echo "$line" >> "$CAMPAIGN/failed.txt"; rm -f "$running"; log "failed: $line (see logs/; in failed.txt)" ;;
  esac
done
