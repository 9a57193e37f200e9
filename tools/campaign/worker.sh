#!/bin/bash
# One campaign worker: runs the line it was on (running_N.txt) or pops the next line of $CAMPAIGN/queue.txt
# (under flock), and runs it to its end from the campaign's frozen code clone ($CAMPAIGN/code, see setup.sh).
# Runs resume from their checkpoints. Lines (plan.txt):
#   "FOLDER ARCH SEED [OVERRIDE ...]"   an evolved run (train.py) into $CAMPAIGN/FOLDER; the domain is FOLDER up
#                                       to its first "_" (e.g. "drive_long cs 0 stop_early=false ...")
#   "baseline FOLDER ALGO SEED"         a gradient-RL baseline (baseline.py) into $CAMPAIGN/baseline_FOLDER
# A run that ends with 0 is done; one that was interrupted or killed (exit 130, 137, 143: a session's end)
# stays in running_N.txt and this worker stops, so the next worker N resumes it; any other exit is logged,
# the line goes to failed.txt, and the worker goes on with the queue.
# Start two (one per core):  (CAMPAIGN=DIR setsid nohup ./worker.sh 1 >/dev/null 2>&1 </dev/null &); the same with 2.
# WORKERS=2: each evolved run evaluates in 2 processes (`workers` is a free setting: the same population).
: "${CAMPAIGN:?set CAMPAIGN to the campaign directory (see tools/campaign/README.md)}"
PY=${PY:-$CAMPAIGN/code/.venv/bin/python}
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
  cd "$CAMPAIGN/code" || exit 1
  if [ "$1" = baseline ]; then
    folder=$2; domain=${folder%%_*}
    $PY baseline.py -m +domain=$domain algo=$3 seed=$4 "${@:5}" hydra.sweep.dir="$CAMPAIGN/baseline_$folder" \
      >> "$CAMPAIGN/logs/baseline_${folder}_w$W.log" 2>&1 < /dev/null
  else
    folder=$1; domain=${folder%%_*}
    $PY train.py -m +domain=$domain arch=$2 seed=$3 workers=$WORKERS "${@:4}" hydra.sweep.dir="$CAMPAIGN/$folder" \
      >> "$CAMPAIGN/logs/${folder}_w$W.log" 2>&1 < /dev/null
  fi
  rc=$?
  log "end $line rc=$rc ($(pwd))"
  case $rc in
    0) rm -f "$running" ;;
    130|137|143) log "stopped: $line stays in running_$W.txt, to be resumed"; break ;;
    *) echo "$line" >> "$CAMPAIGN/failed.txt"; rm -f "$running"; log "failed: $line (see logs/; in failed.txt)" ;;
  esac
done
