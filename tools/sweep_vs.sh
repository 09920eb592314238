#!/usr/bin/env bash
# The default sweep of this checkout beside the same sweep at an older commit, back to back on
# this machine, ROUNDS times; prints wall times and checks the tables agree.
# Usage: tools/sweep_vs.sh COMMIT [ROUNDS] [SWEEP ARGS...]   (from the repository root, after
# `make test` built .venv). Both runs get the same SWEEP ARGS; NEW_ARGS (an environment variable)
# adds arguments to this checkout's run only, e.g. NEW_ARGS="--decision-clock fixed" to compare
# with a commit from before that option.
set -euo pipefail
COMMIT=$1
ROUNDS=${2:-2}
shift $(($# < 2 ? $# : 2))
# shellcheck source=tools/old_tree.sh
source "$(dirname "$0")/old_tree.sh"
run() {  # name, PYTHONPATH, out, args...
  local name=$1 path=$2 out=$3 start end
  shift 3
  start=$(date +%s.%N)
  (cd "$WORK" && PYTHONPATH=$path "$PY" -m beetle_sim.experiments.cli sweep "$@" --out "$out" >"$out.log" 2>&1)
  end=$(date +%s.%N)
  printf '%s: %.1f s\n' "$name" "$(echo "$end - $start" | bc)"
}
for round in $(seq "$ROUNDS"); do
  # shellcheck disable=SC2086
  run "this checkout, round $round" "" "$WORK/new$round" "$@" ${NEW_ARGS:-}
  run "$COMMIT, round $round" "$WORK/base" "$WORK/base$round" "$@"
  cmp "$WORK/new$round/table_s2.csv" "$WORK/base$round/table_s2.csv" && echo "round $round: table_s2.csv identical"
done
