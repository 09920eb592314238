#!/usr/bin/env bash
# The default sweep batched (this checkout) beside the process pool it replaced (commit dd401fc),
# back to back on this machine, ROUNDS times; prints wall times and checks the tables agree.
# Usage: tools/sweep_vs_pool.sh [ROUNDS]   (from the repository root, after `make test` built .venv)
set -euo pipefail
ROUNDS=${1:-2}
ROOT=$(pwd)
PY=$ROOT/.venv/bin/python
WORK=$(mktemp -d)
trap 'git -C "$ROOT" worktree remove --force "$WORK/old" >/dev/null 2>&1 || true; rm -rf "$WORK"' EXIT
git -C "$ROOT" worktree add --detach "$WORK/old" dd401fc >/dev/null 2>&1
# The pool's code as an import tree (the package-dir mapping of pyproject.toml, by hand).
mkdir -p "$WORK/pool"
cp -r "$WORK/old/beetle_sim" "$WORK/pool/"
for d in envs controllers experiments assets; do cp -r "$WORK/old/$d" "$WORK/pool/beetle_sim/$d"; done
run() {  # name, PYTHONPATH, out
  local start end
  start=$(date +%s.%N)
  (cd "$WORK" && PYTHONPATH=$2 "$PY" -m beetle_sim.experiments.cli sweep --out "$3" >"$3.log" 2>&1)
  end=$(date +%s.%N)
  printf '%s: %.1f s\n' "$1" "$(echo "$end - $start" | bc)"
}
for round in $(seq "$ROUNDS"); do
  run "batched, round $round" "" "$WORK/batched$round"
  run "pool (dd401fc), round $round" "$WORK/pool" "$WORK/pool$round"
  cmp "$WORK/batched$round/table_s2.csv" "$WORK/pool$round/table_s2.csv" && echo "round $round: table_s2.csv identical"
done
