"""What the beetle did with each elytra stimulus of the analysed Kp 0.5 navigations, and the
speed gain each kind of answer gave (Fig. 1F as issue 12's Done-when 6 measures it):

    .venv/bin/python tools/elytra_answers.py [--profile P] [--backend B] [--seed S] [--set NAME=VALUE ...]

Runs the replication protocol (19 beetles x 12 trials, the sweep's design and seeds) in one
process, as ``beetle-sim sweep --workers 1`` does, and prints the elytra stimuli of the analysed
Kp 0.5 navigations by the response model's answer (``response.ANSWERS``: answered, frozen,
missed, escaping, woke, feigned), each with its share and its mean gain: the 100 ms-window speed
on the captured trajectory over 0.5 s after the onset minus that over 0.5 s before, as the
records' ``elytra_gains_mm_s`` are. Writes nothing.
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

from beetle_sim.characterization import capture_speed_gains
from beetle_sim.experiments import protocol
from beetle_sim.experiments.calibrate_behaviour import simulate
from beetle_sim.experiments.protocol import ELYTRA_WINDOW_S, SweepConfig
from beetle_sim.experiments.responses import TABLE_S1_KP


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="calibrated")
    parser.add_argument("--backend", default="reduced", choices=("reduced", "physics"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    overrides = {k: float(v) for k, v in (kv.split("=", 1) for kv in args.set)}

    measure = protocol.trial_metrics

    def with_answers(info: dict, path) -> dict:  # the record, and each elytra onset's answer and gain
        out = measure(info, path)
        t, xy = info["trajectory"][:, 0], info["trajectory"][:, 1:3]
        out["elytra_answers"] = [
            (s["answer"], gain[0])
            for s in info["stimuli"]
            if s["kind"] == "elytra" and (gain := capture_speed_gains(t, xy, [s["time_s"]], ELYTRA_WINDOW_S))
        ]
        return out

    protocol.trial_metrics = with_answers
    config = SweepConfig(backend=args.backend, profile=args.profile, seed=args.seed, response_overrides=overrides)
    records = simulate(config)
    chosen = [r for r in records if r["kp"] == TABLE_S1_KP and not r["excluded"]]
    pairs = [p for r in chosen for p in r["elytra_answers"]]
    by_answer = collections.defaultdict(list)
    for answer, gain in pairs:
        by_answer[answer].append(gain)
    gains = np.array([g for _, g in pairs])
    print(f"{args.profile}, {args.backend}, seed {args.seed} {overrides or ''}: {len(pairs)} elytra stimuli")
    recorded = np.mean([g for r in chosen for g in r["elytra_gains_mm_s"]])
    print(f"mean gain {gains.mean():.1f} mm/s (the records' elytra_gains_mm_s: {recorded:.1f})")
    print("| answer | stimuli | share | mean gain (mm/s) |\n|---|---|---|---|")
    for answer, values in sorted(by_answer.items(), key=lambda kv: -len(kv[1])):
        print(f"| {answer} | {len(values)} | {100 * len(values) / len(pairs):.1f} % | {np.mean(values):.1f} |")


if __name__ == "__main__":
    main()
