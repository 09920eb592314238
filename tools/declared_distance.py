"""How near sweeps come to the declared calibration data, as one number each.

    .venv/bin/python tools/declared_distance.py --bank out/cal12 out/sweep_a out/sweep_b ...

For each finished sweep folder (read by ``sweep.load_finished``), every target of ``assets/calibration_data.json`` is
computed as the bank computes it (``calibrate_behaviour.statistics``), its difference from the
paper's value divided by the bank's spread of it (IQR / 1.349 over the bank's draws), squared,
and summed: in total and by group (Table S1's 16 moments, Table S2's 54 cells, the 2 exclusion
counts, Fig. S5A's rise). Lower is nearer; a bank draw's own run is one sample of it, so compare
settings over several seeds. Also prints the Table S1 bins matched (the sweep report's rule),
the unilateral exclusions and the time-outs (all, and in analysed trials). Nothing is written.
This is the distance of docs/measured.md's stop-33 tables (the twelfth bank's spread).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

GROUPS = {"Table S1": "s1/", "Table S2": "s2/", "exclusions": "exclusions/", "Fig. S5A": "s5a/"}


def main() -> None:
    from beetle_sim.experiments import calibrate_behaviour as cb
    from beetle_sim.experiments.analysis import outcome_counts
    from beetle_sim.experiments.sweep import load_finished
    from beetle_sim.reference import load_table_s1

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bank", type=Path, required=True, help="a calibrate-behaviour --out folder (bank.jsonl)")
    parser.add_argument("sweeps", type=Path, nargs="+", help="sweep --out folders")
    args = parser.parse_args()

    targets = cb.load_targets()
    names = [t["name"] for t in targets]
    paper = np.array([t["value"] for t in targets])
    bank = cb.read_bank(args.bank / "bank.jsonl")
    if not bank:
        raise SystemExit(f"{args.bank / 'bank.jsonl'} has no draws")
    _, simulated = cb.bank_matrices(bank, names)
    q75, q25 = np.nanpercentile(simulated, [75, 25], axis=0)
    scale = np.maximum((q75 - q25) / 1.349, 1e-9)
    cells = load_table_s1()
    for folder in args.sweeps:
        _, _, records = load_finished(folder)
        stats = cb.statistics(records)
        z2 = ((np.array([stats.get(n, np.nan) for n in names]) - paper) / scale) ** 2
        parts = {g: np.nansum(z2[[n.startswith(p) for n in names]]) for g, p in GROUPS.items()}
        timeouts = outcome_counts(records)["timeout"]
        print(
            f"{folder}: distance {np.nansum(z2):.0f} ("
            + ", ".join(f"{g} {v:.1f}" for g, v in parts.items())
            + f"); Table S1 bins {cb.table_s1_bins(stats, cells)}/8; unilateral {stats['exclusions/unilateral']:.0f}; "
            f"time-outs {sum(timeouts.values())} ({timeouts['analysed']} analysed)"
        )


if __name__ == "__main__":
    main()
