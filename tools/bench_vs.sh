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
ROOT=$(pwd)
PY=$ROOT/.venv/bin/python
WORK=$(mktemp -d)
trap 'git -C "$ROOT" worktree remove --force "$WORK/old" >/dev/null 2>&1 || true; rm -rf "$WORK"' EXIT
git -C "$ROOT" worktree add --detach "$WORK/old" "$COMMIT" >/dev/null 2>&1
# The old code as an import tree (the package-dir mapping of pyproject.toml, by hand).
mkdir -p "$WORK/base"
cp -r "$WORK/old/beetle_sim" "$WORK/base/"
for d in envs controllers experiments assets; do cp -r "$WORK/old/$d" "$WORK/base/beetle_sim/$d"; done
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
