"""The maximum-a-posteriori point of a calibration's final posterior, beside its median:

    .venv/bin/python tools/posterior_map.py out/cal14 --rounds 2 > out/cal14_map.txt

``calibrate-behaviour`` keeps the final posterior's draws (``posterior_samples.csv``), not its
network. This tool trains the network again from ``DIR/bank.jsonl`` exactly as
``calibrate-behaviour`` did (the same rows in the same order, each round's proposal from the rows
before it, the same seeds), checks that it gives back the stored draws, and runs sbi's MAP
search (``DirectPosterior.map``: gradient ascent on the posterior's log density, in the box
prior's unbounded space) from the stored draws of highest density. Printed: each parameter's
median, MAP and the MAP's log density beside the median's, then the MAP as ``--set`` flags for
``beetle-sim sweep --profile prior``. Nothing is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    import torch

    from beetle_sim.experiments import calibrate_behaviour as cb

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("calibration", type=Path, help="a calibrate-behaviour --out folder")
    parser.add_argument("--draws", type=int, default=800, help="its --draws")
    parser.add_argument("--rounds", type=int, default=1, help="its --rounds")
    parser.add_argument("--seed", type=int, default=0, help="its --seed")
    parser.add_argument("--iterations", type=int, default=1000, help="MAP gradient steps")
    args = parser.parse_args()

    targets = cb.load_targets()
    stored = sorted(cb.read_bank(args.calibration / "bank.jsonl"), key=lambda r: r["index"])
    rows = [r for r in stored if cb.bank_round(r) == 1 and r["index"] < args.draws]
    proposals = {}
    for r in range(2, args.rounds + 1):  # as calibrate_behaviour.run_round trained each proposal
        earlier = [row for row in rows if cb.bank_round(row) < r]
        proposals[r], *_ = cb.train_posterior(earlier, targets, args.seed + r, None, proposals)
        rows += sorted((row for row in stored if cb.bank_round(row) == r), key=lambda row: row["index"])
    posterior, observed, low, high = cb.train_posterior(rows, targets, args.seed, None, proposals)
    params, saved = cb.read_posterior(args.calibration / "posterior_samples.csv")
    again, _ = cb.sample_in_prior(posterior, observed, low, high, len(saved))
    if not np.allclose(again, saved, rtol=0, atol=1e-6):
        raise SystemExit(f"the network trained again does not give back {args.calibration}/posterior_samples.csv")

    start = torch.tensor(saved, dtype=torch.float32)
    best = posterior.map(init_method=start, num_to_optimize=100, num_iter=args.iterations, learning_rate=0.01)
    mode = best.detach().numpy().astype(float)[0]
    median = np.median(saved, axis=0)
    density = posterior.log_prob(torch.tensor(np.stack([median, mode]), dtype=torch.float32)).detach().numpy()
    print(
        f"log density: median {density[0]:.2f}, MAP {density[1]:.2f}; highest stored draw "
        f"{posterior.log_prob(start).max().item():.2f}"
    )
    print("| parameter | prior | median | MAP |")
    print("|---|---|---|---|")
    for n, lo, hi, m, v in zip(params, low, high, median, mode, strict=True):
        print(f"| {n} | {lo:.3g}-{hi:.3g} | {m:.4g} | {v:.4g} |")
    print(" ".join(f"--set {n}={v!r}" for n, v in zip(params, map(float, mode), strict=True)))


if __name__ == "__main__":
    main()
