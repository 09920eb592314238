#!/usr/bin/env bash
# The seven replicates of issue 12's Done-when 4 (results/replicates_calibrated.md): the sweep at
# --seed 0, 1, 2, 3 and at --population-seed 1, 2, 3, into PREFIX_s0 ... PREFIX_p3, then their
# table (tools/replicates_table.py, with the means over the seven).
# Usage: tools/replicates.sh PREFIX [SWEEP ARGS...]   (from the repository root, after `make test`
# built .venv), e.g. tools/replicates.sh out/red44 --backend reduced --set decay_tau_s=0.4
# (~2 min for the seven on the reduced body, 12-16 min on the physics: 12 min 27 s in stop 46
# with --no-figures, which the table does not need). A folder already finished is resumed,
# which only rewrites its report; one from other arguments is refused by the sweep.
set -euo pipefail
PREFIX=$1
shift
BIN=${BIN:-.venv/bin}
folders=()
for replicate in "--seed 0" "--seed 1" "--seed 2" "--seed 3" \
  "--population-seed 1" "--population-seed 2" "--population-seed 3"; do
  tag=$(echo "$replicate" | sed 's/--seed /s/; s/--population-seed /p/')
  # shellcheck disable=SC2086  # the replicate's flag and value are two words
  "$BIN/beetle-sim" sweep $replicate "$@" --out "${PREFIX}_$tag" >"${PREFIX}_$tag.log" 2>&1 ||
    { echo "sweep ${PREFIX}_$tag failed: ${PREFIX}_$tag.log" >&2; exit 1; }
  folders+=("${PREFIX}_$tag")
done
"$BIN/python" "$(dirname "$0")/replicates_table.py" --means "${folders[@]}"
