"""How a bank's draws reach Fig. 1F's elytra gain beside the paper's success:

    .venv/bin/python tools/bank_reach.py out/BANK [--gain 30] [--statistic fig1f/elytra_gain_mm_s]

Reads ``bank.jsonl`` (the prior draws) and prints the statistic's spread over the draws, each
calibrated parameter's Spearman correlation with it and with the mean cell success (the mean of
the nine Table S2 cells' success), how many draws reach the gain, how many of those also have a
mean cell success in the paper's 63.8-77.8 % and unilateral exclusions in 15-45, and the
parameters' medians over all draws beside those over the draws that reach both. Writes nothing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from beetle_sim.experiments import calibrate_behaviour as cb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bank", type=Path)
    parser.add_argument("--gain", type=float, default=30.0)
    parser.add_argument("--statistic", default="fig1f/elytra_gain_mm_s")
    args = parser.parse_args()
    rows = [r for r in cb.read_bank(args.bank / "bank.jsonl") if cb.bank_round(r) == 1]
    names = cb.bank_params(rows)
    theta = np.array([[r["theta"][n] for n in names] for r in rows])

    gain = np.array([r["stats"][args.statistic] for r in rows], dtype=float)  # null (undefined): NaN
    success = np.array([cb.mean_of(r["stats"], "/success") for r in rows])  # as the report's reachability
    unilateral = np.array([r["stats"]["exclusions/unilateral"] for r in rows], dtype=float)
    low, high = cb.SUCCESS_CI_LOW_PCT, cb.SUCCESS_CI_HIGH_PCT
    reach = gain >= args.gain
    both = reach & (success >= low) & (success <= high)
    band = both & (unilateral >= cb.UNILATERAL_BAND[0]) & (unilateral <= cb.UNILATERAL_BAND[1])
    p10, p50, p90 = np.nanpercentile(gain, [10, 50, 90])
    top = np.nanmax(gain)
    print(f"{len(rows)} draws; {args.statistic}: median {p50:.1f}, 10-90 % {p10:.1f}-{p90:.1f}, max {top:.1f}")
    print(
        f"at least {args.gain:g}: {reach.sum()}; and mean cell success {low}-{high} %: {both.sum()}; "
        f"and unilateral {cb.UNILATERAL_BAND[0]:g}-{cb.UNILATERAL_BAND[1]:g}: {band.sum()}"
    )
    print("| parameter | Spearman with the gain | with mean cell success | median, all | median, reaching both |")
    print("|---|---|---|---|---|")
    for k, n in enumerate(names):
        reached = f"{np.median(theta[both, k]):.3g}" if both.any() else "-"
        print(
            f"| `{n}` | {spearmanr(theta[:, k], gain)[0]:+.2f} | {spearmanr(theta[:, k], success)[0]:+.2f} "
            f"| {np.median(theta[:, k]):.3g} | {reached} |"
        )


if __name__ == "__main__":
    main()
