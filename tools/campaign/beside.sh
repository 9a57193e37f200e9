#!/usr/bin/env bash
# Run a command beside the campaign at low priority: tools/campaign/beside.sh make test
# `nice` does not help across sessions (the kernel shares the cores between autogroups first);
# this starts the command in a new session and lowers that session's autogroup (README.md).
set -euo pipefail
[ $# -gt 0 ] || { echo "usage: $0 COMMAND [ARGS...]  (runs it in a new session at autogroup nice 15)" >&2; exit 2; }
exec setsid --wait bash -c 'echo 15 > /proc/self/autogroup 2>/dev/null || echo "beside.sh: cannot lower the autogroup (no /proc/self/autogroup); running at normal priority" >&2; exec "$@"' beside "$@"
