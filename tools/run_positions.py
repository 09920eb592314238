"""A sweep's turning angles by a stimulus's place in its one-antenna run, over every trial and Kp.

    .venv/bin/python tools/run_positions.py OUT [OUT ...]

For each sweep folder: the unilateral exclusions, the success over analysed trials, and per
frequency bin the mean turning angle (in the stimulated direction) of the first stimulus of a
run against the third or later, with the count of the latter. The report's own table
(``experiments/responses.turning_by_run_position``) is this over the analysed Kp 0.5 navigations;
this diagnostic takes every trial, so the excluded one-sided runs are in it
(docs/measured.md, "Why the high bins and the one-sided runs go together").
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from beetle_sim.characterization import FREQUENCY_BINS_HZ, frequency_bin
from beetle_sim.experiments.analysis import exclusion_counts
from beetle_sim.experiments.sweep import read_records
from beetle_sim.stimuli import turn_sign


def summary(out: Path) -> str:
    records = [r for f in sorted((out / "records").glob("*.jsonl")) for r in read_records(f)]
    turns: dict[tuple[int, int], list[float]] = {}  # (bin, place: 1, 2 or 3 for third or later)
    for r in records:
        n = len(r["turning_angles_deg"])  # a trial's last stimulus may end it before its turn is measured
        for angle, side, place, hz in zip(
            r["turning_angles_deg"],
            r["turn_sides"][:n],
            r["turn_run_positions"][:n],
            r["frequencies_hz"][:n],
            strict=True,
        ):
            turns.setdefault((frequency_bin(hz), min(place, 3)), []).append(turn_sign(side) * angle)
    e = exclusion_counts(records)
    cells = []
    for k, (low, high) in enumerate(FREQUENCY_BINS_HZ):
        first, later = turns.get((k, 1), []), turns.get((k, 3), [])
        cells.append(f"{low}-{high} Hz {np.mean(first):.0f} / {np.mean(later):.0f} deg ({len(later)})")
    success = 100.0 * e["successes"] / max(e["analysed"], 1)
    return f"{out}: unilateral {e['unilateral']}, success {success:.1f} %; 1st / 3rd+ of a run: " + "; ".join(cells)


if __name__ == "__main__":
    for folder in sys.argv[1:]:
        print(summary(Path(folder)))
