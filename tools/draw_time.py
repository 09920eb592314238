"""Wall time of calibration bank draws in one process, this checkout or an older one:

    .venv/bin/python tools/draw_time.py --beetles 19 --repeats 3

One draw is what ``calibrate-behaviour`` simulates per bank line: the replication protocol for
``--beetles`` beetles (12 trials each) on the reduced body, at the prior's draw 0. A warm-up draw
of one beetle comes first (imports, the reduced body's table). Prints one JSON line: each
repeat's seconds and the draw's statistics' SHA-256, so two checkouts can be compared for speed
and for results (``tools/old_tree.sh`` lays an older commit out as an import tree; run this file
with ``PYTHONPATH`` at it). Nothing is written.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time

from beetle_sim.experiments import calibrate_behaviour as cb


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--beetles", type=int, default=19)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    theta = cb.prior_draws(0, 1)[0]
    cb.simulate_unit((0, theta, 1))
    seconds, digest = [], None
    for _ in range(args.repeats):
        started = time.perf_counter()
        row = cb.simulate_unit((0, theta, args.beetles))
        seconds.append(round(time.perf_counter() - started, 2))
        digest = hashlib.sha256(json.dumps(row["stats"], sort_keys=True).encode()).hexdigest()[:16]
    print(json.dumps({"beetles": args.beetles, "seconds": seconds, "stats_sha256": digest}))


if __name__ == "__main__":
    main()
