"""Posterior predictive runs of a calibration's posterior, one line per draw:

    .venv/bin/python tools/posterior_predictive.py out/cal14 --draws 20 --workers 2

Each draw of ``DIR/posterior_samples.csv`` (the first ``--draws`` of the calibration's seeded
shuffle, as ``calibrate-behaviour``'s predictive checks take them, on new trial seeds) is the
replication protocol on the reduced backend (``calibrate_behaviour.predictive``). Printed per
draw: the mean cell success (Table S2's nine cells), the unilateral exclusions, the Table S1
bins matched in the Kp 0.5 navigations and Fig. S5A's rise; then how many draws meet the
success interval and Table S1 together. Nothing is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    from beetle_sim.executor import Executor
    from beetle_sim.experiments import calibrate_behaviour as cb
    from beetle_sim.reference import load_table_s1

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("calibration", type=Path, help="a calibrate-behaviour --out folder")
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    params, samples = cb.read_posterior(args.calibration / "posterior_samples.csv")
    targets = cb.load_targets()
    paper = {t["name"]: t["value"] for t in targets}
    cells = load_table_s1()
    with Executor(args.workers) as ex:
        sims = cb.predictive(ex, samples, params, args.draws, args.seed, 19)
    both = 0
    for sim in sorted(sims, key=lambda s: s["index"]):
        stats = sim["stats"]
        success = cb.mean_of(stats, "/success")
        bins = cb.table_s1_bins(stats, cells)
        both += bool(cb.SUCCESS_CI_LOW_PCT <= success <= cb.SUCCESS_CI_HIGH_PCT and bins >= 6)
        print(
            f"draw {sim['index']}: mean cell success {success:.1f} % (paper {cb.mean_of(paper, '/success'):.1f}); "
            f"unilateral {stats['exclusions/unilateral']:.0f}; Table S1 {bins}/8; "
            f"Fig. S5A {stats['s5a/failure_rise_points']:+.1f}"
        )
    print(f"{both} of {len(sims)} draws with mean cell success in 63.8-77.8 % and Table S1 >= 6/8")


if __name__ == "__main__":
    main()
