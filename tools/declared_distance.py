"""How near sweeps come to the declared calibration data, as one number each.

    .venv/bin/python tools/declared_distance.py --bank out/cal12 out/sweep_a out/sweep_b ...
    .venv/bin/python tools/declared_distance.py --bank out/cal12 --rows-of out/cal14

For each finished sweep folder (read by ``sweep.load_finished``), every target of ``assets/calibration_data.json`` is
computed as the bank computes it (``calibrate_behaviour.statistics``), its difference from the
paper's value divided by the bank's spread of it (IQR / 1.349 over the bank's draws), squared,
and summed: in total and by group (Table S1's 16 moments, Table S2's 54 cells, the 2 exclusion
counts, Fig. S5A's rise). Lower is nearer; a bank draw's own run is one sample of it, so compare
settings over several seeds. Also prints the Table S1 bins matched (the sweep report's rule),
the unilateral exclusions and the time-outs (all, and in analysed trials). ``--rows-of DIR``
scores instead every row of another bank (each draw's own run), round by round: the distance's
median, 10th percentile and least, the draws with Table S1 in 6 or more and in all 8 bins, and
those with 15-45 unilateral exclusions. Nothing is written.
This is the distance of docs/measured.md's stop-33 tables (the twelfth bank's spread).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

GROUPS = {"Table S1": "s1/", "Table S2": "s2/", "exclusions": "exclusions/", "Fig. S5A": "s5a/"}


def spread(bank: Path, names: list[str]) -> np.ndarray:
    """Each target's spread over a bank's draws (IQR / 1.349), the distance's scale."""
    from beetle_sim.experiments import calibrate_behaviour as cb

    rows = cb.read_bank(bank / "bank.jsonl")
    if not rows:
        raise SystemExit(f"{bank / 'bank.jsonl'} has no draws")
    _, simulated = cb.bank_matrices(rows, names)
    q75, q25 = np.nanpercentile(simulated, [75, 25], axis=0)
    return np.maximum((q75 - q25) / 1.349, 1e-9)


def reference(bank: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The declared targets' names, the paper's values and ``bank``'s spread of each: what
    ``distance`` measures against."""
    from beetle_sim.experiments import calibrate_behaviour as cb

    targets = cb.load_targets()
    names = [t["name"] for t in targets]
    return names, np.array([t["value"] for t in targets]), spread(bank, names)


def distance(stats: dict, names: list[str], paper: np.ndarray, scale: np.ndarray) -> dict[str, float]:
    """A run's statistics' distance to the paper's values: by group (``GROUPS``) and in all."""
    z2 = ((np.array([stats.get(n, np.nan) for n in names]) - paper) / scale) ** 2
    parts = {g: float(np.nansum(z2[[n.startswith(p) for n in names]])) for g, p in GROUPS.items()}
    return {**parts, "all": float(np.nansum(z2))}


def main() -> None:
    from beetle_sim.experiments import calibrate_behaviour as cb
    from beetle_sim.experiments.analysis import outcome_counts
    from beetle_sim.experiments.sweep import load_finished
    from beetle_sim.reference import load_table_s1

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bank", type=Path, required=True, help="a calibrate-behaviour --out folder (bank.jsonl)")
    parser.add_argument("sweeps", type=Path, nargs="*", help="sweep --out folders")
    parser.add_argument("--rows-of", type=Path, default=None, help="a calibrate-behaviour --out folder to score")
    args = parser.parse_args()

    names, paper, scale = reference(args.bank)
    cells = load_table_s1()
    if args.rows_of is not None:
        rows = cb.read_bank(args.rows_of / "bank.jsonl")
        _, x = cb.bank_matrices(rows, names)  # a missing navigation time: the bank's mean, as the fit reads it
        z2 = np.nansum(((x - paper) / scale) ** 2, axis=1)
        rounds = np.array([cb.bank_round(r) for r in rows])
        for r in sorted(set(rounds.tolist())):
            mine = [row for row, k in zip(rows, rounds, strict=True) if k == r]
            d = z2[rounds == r]
            bins = np.array([cb.table_s1_bins(row["stats"], cells) for row in mine])
            unilateral = np.array([row["stats"]["exclusions/unilateral"] for row in mine])
            print(
                f"{args.rows_of} round {r}: {len(mine)} draws; distance median {np.median(d):.0f}, 10th percentile "
                f"{np.percentile(d, 10):.0f}, least {d.min():.0f}; Table S1 >= 6 bins {(bins >= 6).sum()}, "
                f"8 bins {(bins == 8).sum()}; unilateral 15-45 {((unilateral >= 15) & (unilateral <= 45)).sum()}"
            )
    for folder in args.sweeps:
        _, _, records = load_finished(folder)
        stats = cb.statistics(records)
        parts = distance(stats, names, paper, scale)
        timeouts = outcome_counts(records)["timeout"]
        print(
            f"{folder}: distance {parts.pop('all'):.0f} ("
            + ", ".join(f"{g} {v:.1f}" for g, v in parts.items())
            + f"); Table S1 bins {cb.table_s1_bins(stats, cells)}/8; unilateral {stats['exclusions/unilateral']:.0f}; "
            f"time-outs {sum(timeouts.values())} ({timeouts['analysed']} analysed)"
        )


if __name__ == "__main__":
    main()
