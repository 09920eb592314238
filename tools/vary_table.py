"""A ``sweep --vary`` run repeated over seeds, as one markdown row per variant (the mean over seeds):

    .venv/bin/python tools/vary_table.py --bank out/cal12 out/probe_seed0 out/probe_seed1 out/probe_seed2

Each folder is one ``beetle-sim sweep ... --vary NAME=V ... --out DIR`` (the same variants, other
``--seed``); its main sweep is the row "(as set)", each ``vary/NAME=V`` a row of its own. Per
row, averaged over the folders: the success over analysed trials, the unilateral exclusions, the
time-outs in analysed trials, the Table S1 bins matched in the Kp 0.5 navigations, Fig. S5A's
rise, the linear speed of the t_update 2.0 cells, and the distance to the declared calibration
data by group (``tools/declared_distance.py``'s: each target's difference from the paper's over
``--bank``'s spread of it, squared and summed). Nothing is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    from declared_distance import distance, reference  # this folder's tool (run as a script)

    from beetle_sim.experiments import calibrate_behaviour as cb
    from beetle_sim.experiments.analysis import analysed, outcome_counts
    from beetle_sim.experiments.sweep import load_finished
    from beetle_sim.reference import load_table_s1

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bank", type=Path, required=True, help="a calibrate-behaviour --out folder (bank.jsonl)")
    parser.add_argument("runs", type=Path, nargs="+", help="sweep --vary --out folders, one per seed")
    args = parser.parse_args()

    names, paper, scale = reference(args.bank)
    cells = load_table_s1()

    def row(folder: Path) -> dict:
        _, _, records = load_finished(folder)
        stats = cb.statistics(records)
        d = distance(stats, names, paper, scale)
        return {
            "success %": 100 * np.mean([r["outcome"] == "reached" for r in analysed(records)]),
            "unilateral": stats["exclusions/unilateral"],
            "analysed time-outs": outcome_counts(records)["timeout"]["analysed"],
            "Table S1 bins": cb.table_s1_bins(stats, cells),
            "Fig. S5A (points)": stats["s5a/failure_rise_points"],
            "speed t 2.0 (mm/s)": cb.mean_of({k: stats[k] for k in stats if k.startswith("s2/2/")}, "/linear_speed"),
            "distance Table S2": d["Table S2"],
            "distance all": d["all"],
        }

    labels = ["(as set)", *sorted(p.name for p in (args.runs[0] / "vary").iterdir())]
    table = {}
    for label in labels:
        rows = [row(run if label == "(as set)" else run / "vary" / label) for run in args.runs]
        table[label] = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
    columns = list(next(iter(table.values())))
    print(f"| variant (mean of {len(args.runs)} seeds) | " + " | ".join(columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for label, values in table.items():
        print(f"| {label} | " + " | ".join(f"{values[c]:.1f}" for c in columns) + " |")
    print("Paper: success 71.3 %, unilateral 30, Table S1 8 bins, Fig. S5A +23, speed at t_update 2.0 10.6 mm/s.")


if __name__ == "__main__":
    main()
