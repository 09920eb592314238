#!/usr/bin/env bash
# An import tree of this checkout's HEAD with another fit (and optionally another calibrated
# profile) as its assets, so a command runs on them without touching the checkout:
#   tools/fit_tree.sh TREE FIT_JSON [CALIBRATION_DIR]
#   cd TREE && PYTHONPATH=$PWD/base ../../.venv/bin/python -m beetle_sim.experiments.cli COMMAND ...
# FIT_JSON becomes assets/response_fit.json (`beetle-sim fit --out`); CALIBRATION_DIR's
# calibrated.json and posterior_samples.csv (a `calibrate-behaviour --out` folder) become the
# `calibrated` profile. The layout is pyproject.toml's package-dir mapping, by hand
# (tools/old_tree.sh). TREE is made anew; keep it under out/ (ignored).
set -euo pipefail
TREE=$1
FIT=$2
CAL=${3:-}
rm -rf "$TREE"
mkdir -p "$TREE/base"
git archive HEAD beetle_sim envs controllers experiments assets | tar -x -C "$TREE"
mv "$TREE/beetle_sim" "$TREE/base/"
for d in envs controllers experiments assets; do mv "$TREE/$d" "$TREE/base/beetle_sim/$d"; done
cp "$FIT" "$TREE/base/beetle_sim/assets/response_fit.json"
if [ -n "$CAL" ]; then
  cp "$CAL/calibrated.json" "$TREE/base/beetle_sim/assets/profiles/calibrated.json"
  cp "$CAL/posterior_samples.csv" "$TREE/base/beetle_sim/assets/profiles/calibrated_posterior.csv"
fi
echo "$TREE: the package of HEAD with $FIT${CAL:+ and the profile of $CAL}"
