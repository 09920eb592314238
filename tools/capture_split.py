"""The default sweep's Kp 0.5 responses read through the motion capture, as its records (and the
paper) read them, and from the body's true poses:

    .venv/bin/python tools/capture_split.py [--profile P] [--backend B] [--seed S]
        [--fit FIT_FILE] [--set NAME=VALUE ...]

Runs the replication protocol (19 beetles x 12 trials, the sweep's design and seeds) in one
process, as ``beetle-sim sweep --workers 1`` does, and prints over the analysed Kp 0.5
navigations: the success, the unilateral exclusions, Table S1 as every report scores it, the
elytra gain as the records give it, and both gains and the untrimmed turning means per bin on
the true and the captured trajectories, and on the captured one read as if its 0.1 s average
were centred on each frame (an offline analysis could centre it; the paper does not say).
``--fit`` puts another fit file's fitted values (``beetle-sim fit --out``) on top of the
profile, which is otherwise built on the installed fit; ``--set`` overrides any model field
(numbers only). Writes nothing.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from beetle_sim.characterization import FREQUENCY_BINS_HZ, capture_speed_gains, capture_turning_angles
from beetle_sim.experiments import protocol
from beetle_sim.experiments.protocol import ELYTRA_WINDOW_S, TURN_WINDOW_S, SweepConfig, design
from beetle_sim.experiments.responses import TABLE_S1_KP, elytra_gain, navigation_table_s1, table_s1_match
from beetle_sim.experiments.sweep import run_chunk
from beetle_sim.response import ResponseParams

CENTRED_SHIFT = 4
"""Frames a 10-frame trailing average lags a centred one by (rounded down from 4.5)."""


def _readings(info: dict) -> dict:
    """The record's two response measures on the true, the captured and the centred trajectory."""
    out = {}
    centred = info["trajectory"].copy()  # the same average centred on each frame: 4 frames earlier
    centred[:-CENTRED_SHIFT, 1:] = centred[CENTRED_SHIFT:, 1:]
    onsets = {kind: [s["time_s"] for s in info["stimuli"] if s["kind"] == kind] for kind in ("antenna", "elytra")}
    for name, traj in (("true", info["true_trajectory"]), ("captured", info["trajectory"]), ("centred", centred)):
        out[name] = {
            "angles": capture_turning_angles(traj[:, 0], np.unwrap(traj[:, 3]), onsets["antenna"], TURN_WINDOW_S),
            "gains": capture_speed_gains(traj[:, 0], traj[:, 1:3], onsets["elytra"], ELYTRA_WINDOW_S),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="calibrated")
    parser.add_argument("--backend", default="reduced", choices=("reduced", "physics"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fit", default=None, help="a fit file whose fitted values go on top of the profile")
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    overrides = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
    if args.fit:
        fitted = json.loads(open(args.fit).read())["fitted"]
        fit = ResponseParams().with_fit(fitted)  # every fitted field, checked and frozen as a fit file's are
        overrides.update({name: getattr(fit, name) for name in fitted})
    config = SweepConfig(backend=args.backend, profile=args.profile, response_overrides=overrides, seed=args.seed)

    readings = []
    metrics = protocol.trial_metrics

    def trial_metrics(info, path):  # the record as the sweep writes it, and both readings beside it
        readings.append(_readings(info))
        return metrics(info, path)

    protocol.trial_metrics = trial_metrics
    specs = design(config)
    work = [([s for s in specs if s.beetle == b], None) for b in range(config.beetles)]
    try:  # as one sweep chunk of every beetle, the physics bodies on both cores
        records = list(run_chunk((config, work, 2 if args.backend == "physics" else 1)))
    finally:
        protocol.trial_metrics = metrics

    analysed = [not r["excluded"] for r in records]
    print(
        f"{args.profile}, {args.backend}, seed {args.seed}{', fit ' + args.fit if args.fit else ''}: success "
        f"{100 * np.mean([r['success'] for r, a in zip(records, analysed, strict=True) if a]):.1f} % of analysed, "
        f"{sum(r['exclusion'] == 'unilateral' for r in records)} unilateral"
    )
    print(f"Table S1 in the navigations: {table_s1_match(navigation_table_s1(records))}")
    print(f"elytra gain (records): {elytra_gain(records)}")
    chosen = [(r, m) for r, m, a in zip(records, readings, analysed, strict=True) if a and r["kp"] == TABLE_S1_KP]
    for name in ("true", "captured", "centred"):
        gains = [g for _, m in chosen for g in m[name]["gains"]]
        print(f"{name:>9}: elytra gain {np.mean(gains):.1f} mm/s (n {len(gains)})")
    sides = np.array([s for r, _ in chosen for s in r["turn_sides"]])
    freqs = np.array([f for r, _ in chosen for f in r["frequencies_hz"][: len(r["turn_sides"])]])
    for name in ("true", "captured", "centred"):
        angles = np.array([a for r, m in chosen for a in m[name]["angles"][: len(r["turn_sides"])]])
        means = []
        for side in ("left", "right"):
            for low, high in FREQUENCY_BINS_HZ:
                pick = (sides == side) & (freqs >= low) & (freqs <= high)
                means.append(f"{angles[pick].mean():.1f}" if pick.any() else "nan")
        print(f"{name:>9}: untrimmed turning means, left then right by bin: {' '.join(means)}")


if __name__ == "__main__":
    main()
