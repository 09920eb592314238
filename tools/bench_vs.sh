#!/usr/bin/env bash
# `beetle-sim bench` of this checkout beside the same bench at an older commit, back to back on
# this machine, ROUNDS times; prints each run's real-time factors as JSON lines.
# Usage: tools/bench_vs.sh COMMIT [ROUNDS] [BENCH ARGS...]   (from the repository root, after
# `make test` built .venv). Both runs get the same BENCH ARGS; NEW_ARGS (an environment variable)
# adds arguments to this checkout's run only.
set -euo pipefail
COMMIT=$1
ROUNDS=${2:-1}
shift $(($# < 2 ? $# : 2))
# shellcheck source=tools/old_tree.sh
source "$(dirname "$0")/old_tree.sh"
run() {  # name, PYTHONPATH, args...
  local name=$1 path=$2
  shift 2
  printf '%s: ' "$name"
  (cd "$WORK" && PYTHONPATH=$path "$PY" -m beetle_sim.experiments.cli bench --json "$@" 2>/dev/null | tail -n 1)
}
for round in $(seq "$ROUNDS"); do
  # shellcheck disable=SC2086
  run "this checkout, round $round" "" "$@" ${NEW_ARGS:-}
  run "$COMMIT, round $round" "$WORK/base" "$@"
done
