"""What the beetle did with each elytra stimulus of the analysed Kp 0.5 navigations, and the
speed gain each kind of answer gave (Fig. 1F as issue 12's Done-when 6 measures it):

    .venv/bin/python tools/elytra_answers.py [--profile P] [--backend B] [--seed S] [--set NAME=VALUE ...]

Runs the replication protocol (19 beetles x 12 trials, the sweep's design and seeds) in one
process, as ``beetle-sim sweep --workers 1`` does, and prints ``responses.elytra_by_answer``
over its records: the elytra stimuli by the response model's answer (``response.ANSWERS``:
answered, frozen, missed, escaping, woke, feigned), each with its share and its mean gain (the
records' ``elytra_gains_mm_s``, beside which they carry ``elytra_answers``). Every sweep's report
gives the same split in a sentence. ``--by-previous`` also splits each answer by the stimulus
before it (elytra, antenna or none) and prints the two window speeds the gain is the difference
of (0.5 s before the onset and 0.5 s after) and the fastest 100 ms window after it. ``--trials K``
lists the K analysed Kp 0.5 trials with the most stimuli the beetle did not answer (neither
answered nor woke), with their outcome, navigation time and mean gain. Writes nothing.
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

from beetle_sim.characterization import capture_window_speeds, speed_gain_onsets
from beetle_sim.experiments import protocol
from beetle_sim.experiments.calibrate_behaviour import simulate
from beetle_sim.experiments.protocol import ELYTRA_WINDOW_S, SweepConfig
from beetle_sim.experiments.responses import ANSWERING, TABLE_S1_KP, elytra_by_answer, elytra_gain


def _with_window_speeds(measure):
    """``trial_metrics`` whose record also holds, per measured elytra onset, the kind of the
    stimulus before it and its window speeds (``characterization.capture_window_speeds``)."""

    def wrapped(info: dict, path) -> dict:
        out = measure(info, path)
        t, xy = info["trajectory"][:, 0], info["trajectory"][:, 1:3]
        stimuli = info["stimuli"]
        elytra = [j for j, s in enumerate(stimuli) if s["kind"] == "elytra"]
        onsets = [stimuli[j]["time_s"] for j in elytra]
        kept = speed_gain_onsets(t, onsets, ELYTRA_WINDOW_S)
        previous = [stimuli[j - 1]["kind"] if j else "none" for j, k in zip(elytra, kept, strict=True) if k]
        speeds = capture_window_speeds(t, xy, onsets, ELYTRA_WINDOW_S)
        out["elytra_speeds"] = [(p, *v) for p, v in zip(previous, speeds, strict=True)]
        return out

    return wrapped


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="calibrated")
    parser.add_argument("--backend", default="reduced", choices=("reduced", "physics"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--by-previous", action="store_true")
    parser.add_argument("--trials", type=int, default=0, metavar="K")
    args = parser.parse_args()
    if args.by_previous:
        protocol.trial_metrics = _with_window_speeds(protocol.trial_metrics)
    overrides = {k: float(v) for k, v in (kv.split("=", 1) for kv in args.set)}
    config = SweepConfig(backend=args.backend, profile=args.profile, seed=args.seed, response_overrides=overrides)
    records = simulate(config)
    total = elytra_gain(records)
    print(f"{args.profile}, {args.backend}, seed {args.seed} {overrides or ''}: {total['n']} elytra stimuli")
    print(f"mean gain {total['mean_mm_s']:.1f} mm/s")
    print("| answer | stimuli | share | mean gain (mm/s) |\n|---|---|---|---|")
    for row in sorted(elytra_by_answer(records), key=lambda r: -r["n"]):
        if row["n"]:
            print(f"| {row['answer']} | {row['n']} | {row['share_pct']:.1f} % | {row['mean_mm_s']:.1f} |")
    if args.by_previous:
        groups = collections.defaultdict(list)
        for r in records:
            if r["kp"] == TABLE_S1_KP and not r["excluded"]:
                for answer, (previous, *speeds) in zip(r["elytra_answers"], r["elytra_speeds"], strict=True):
                    groups[answer, previous].append(speeds)
        print("\n| answer | stimulus before | stimuli | speed before (mm/s) | after | fastest window after |")
        print("|---|---|---|---|---|---|")
        for (answer, previous), rows in sorted(groups.items(), key=lambda kv: -len(kv[1])):
            before, after, top = np.mean(rows, axis=0)
            print(f"| {answer} | {previous} | {len(rows)} | {before:.1f} | {after:.1f} | {top:.1f} |")

    if args.trials:
        chosen = [r for r in records if r["kp"] == TABLE_S1_KP and not r["excluded"]]
        silent = [sum(a not in ANSWERING for a in r["elytra_answers"]) for r in chosen]
        print(f"\n{sum(silent)} unanswered elytra stimuli in {len(chosen)} analysed Kp 0.5 trials; the most:")
        print("| beetle | trial | outcome | navigation time (s) | elytra stimuli | unanswered | mean gain (mm/s) |")
        print("|---|---|---|---|---|---|---|")
        for n, r in sorted(zip(silent, chosen, strict=True), key=lambda nr: -nr[0])[: args.trials]:
            gains = r["elytra_gains_mm_s"]
            mean = f"{np.mean(gains):.1f}" if gains else "-"
            print(
                f"| {r['beetle']} | {r['trial'] + 1} | {r['outcome']} | {r['navigation_time_s']:.0f} | {len(gains)} "
                f"| {n} | {mean} |"
            )


if __name__ == "__main__":
    main()
