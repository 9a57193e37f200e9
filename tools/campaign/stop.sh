#!/bin/bash
# End a session's share of the campaign cleanly: no worker starts a new run, every run saves its checkpoint
# and exits, and the line of each run that was in progress is kept in running_N.txt for worker N to resume.
set -u
: "${CAMPAIGN:?set CAMPAIGN to the campaign directory}"
pkill -f "worker.sh" || true                      # first, or a worker would pop the next line when its run exits
pkill -TERM -f "train.py -m|baseline.py" || true  # each run saves its checkpoint (train.py: exit 130)
for _ in $(seq 240); do pgrep -f "train.py -m|baseline.py" > /dev/null || break; sleep 0.5; done
pgrep -af "train.py -m|baseline.py" && echo "some runs are still exiting" >&2
# the lines started and not ended, per worker, from the log (a worker older than running_N.txt kept none)
awk '$2 == "worker" && $4 == "start" { w=$3; $1=$2=$3=$4=""; sub(/^ +/, ""); line[w]=$0 }
     $2 == "worker" && $4 == "end"   { delete line[$3] }
     END { for (w in line) print w "\t" line[w] }' "$CAMPAIGN/logs/queue.log" |
while IFS=$'\t' read -r w line; do
  [ -s "$CAMPAIGN/running_$w.txt" ] || echo "$line" > "$CAMPAIGN/running_$w.txt"
done
for f in "$CAMPAIGN"/running_*.txt; do
  [ -s "$f" ] || continue
  w=$(basename "$f" .txt); w=${w#running_}
  echo "$(date -u +%FT%TZ) session end: worker $w stopped during '$(cat "$f")' (running_$w.txt; the next worker $w resumes it)" >> "$CAMPAIGN/logs/queue.log"
  echo "in progress: worker $w: $(cat "$f")"
done
