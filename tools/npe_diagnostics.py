"""Where a calibration bank's final posterior puts its point estimate, and why it leaks.

    .venv/bin/python tools/npe_diagnostics.py out/cal11 [--draws 400]

Retrains the final NPE as ``beetle-sim calibrate-behaviour`` does (its ``train_posterior``, on
the bank's first ``--draws`` draws), then prints:
- the point estimate from the network's first batch of draws (at the command's ``--seed``
  within a few parts in a thousand of ``calibrated.json``'s, which may draw more batches; another
  ``--seed`` here is the same bank's posterior from a network trained from another seed);
- the network's log density at the point estimate (each parameter's median of the draws inside
  the prior) beside the draws' own, and at their mean;
- per parameter, the share of the network's draws below and above its prior bracket, and the
  share for which it is the only bound broken;
- every calibration target whose paper value lies outside the 2-98 % range of what the bank
  simulated (where the network has to extrapolate).
Nothing is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    import torch

    from beetle_sim.experiments import calibrate_behaviour as cb

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bank", type=Path, help="a calibrate-behaviour --out folder (its bank.jsonl)")
    parser.add_argument("--draws", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0, help="calibrate-behaviour's --seed")
    args = parser.parse_args()

    # in index order, as the command trains on it (the file is in the order the draws finished)
    rows = sorted(cb.read_bank(args.bank / "bank.jsonl"), key=lambda r: r["index"])
    bank = [r for r in rows if cb.bank_round(r) == 1 and r["index"] < args.draws]
    targets = cb.load_targets()
    params = cb.bank_params(bank)
    posterior, observed, low, high = cb.train_posterior(bank, targets, args.seed)
    # The same draws as fit_posterior's (4 x its 2000), kept the same way.
    drawn = posterior.sample((8000,), x=observed, show_progress_bars=False, reject_outside_prior=False)
    drawn = drawn.detach().numpy().astype(float)
    outside = (drawn < low) | (drawn > high)
    kept = drawn[~outside.any(axis=1)][:2000]
    print(f"{len(bank)} draws, {len(params)} parameters; leakage {outside.any(axis=1).mean():.1%}, {len(kept)} kept")

    def log_density(points: np.ndarray) -> np.ndarray:
        values = posterior.log_prob(torch.tensor(points, dtype=torch.float32), x=observed)
        return values.detach().numpy()

    print("point estimate (each parameter's median of the kept draws of the first batch):")
    print("  " + ", ".join(f"{n} {v:.4g}" for n, v in zip(params, np.median(kept, axis=0), strict=True)))
    densities = log_density(kept)
    median, mean = np.median(kept, axis=0), kept.mean(axis=0)
    at_median = float(log_density(median[None])[0])
    print(
        f"log density of the kept draws: median {np.median(densities):.2f}, 5-95 % "
        f"{np.percentile(densities, 5):.2f} to {np.percentile(densities, 95):.2f}, highest {densities.max():.2f}"
    )
    print(
        f"at the point estimate (medians) {at_median:.2f}, above {np.mean(densities < at_median):.1%} of the draws; "
        f"at their mean {float(log_density(mean[None])[0]):.2f}"
    )
    print("\nparameter, prior bracket: share of the network's draws below / above it / breaking only it")
    only = outside & (outside.sum(axis=1, keepdims=True) == 1)
    for j, name in enumerate(params):
        below, above = (drawn[:, j] < low[j]).mean(), (drawn[:, j] > high[j]).mean()
        print(f"  {name:28s} [{low[j]:.4g}, {high[j]:.4g}]  {below:6.1%} {above:6.1%} {only[:, j].mean():6.1%}")
    _, x = cb.bank_matrices(bank, [t["name"] for t in targets])
    print("\ntargets outside the bank's 2-98 % range (paper value, bank 2-98 %, the paper's quantile in the bank)")
    for k, target in enumerate(targets):
        column = x[:, k]
        q = float(np.mean(column < target["value"]))
        if q < 0.02 or q > 0.98:
            lo, hi = np.percentile(column, [2, 98])
            print(f"  {target['name']:34s} {target['value']:8.3g}   {lo:8.3g} to {hi:8.3g}   {q:.3f}")


if __name__ == "__main__":
    main()
