"""A sweep's turning angles by a stimulus's place in its one-antenna run, over every trial and Kp.

    .venv/bin/python tools/run_positions.py OUT [OUT ...]

For each sweep folder: the unilateral exclusions, the success over analysed trials, and per
frequency bin the mean turning angle (in the stimulated direction) of the first stimulus of a
run against the third or later, with the count of the latter. It is the report's own measure
(``experiments/responses.turning_by_run_position``), which the report takes over the analysed
Kp 0.5 navigations, here over every trial, so the excluded one-sided runs are in it
(docs/measured.md, "Why the high bins and the one-sided runs go together").
"""

from __future__ import annotations

import sys
from pathlib import Path

from beetle_sim.experiments.analysis import exclusion_counts
from beetle_sim.experiments.responses import turning_by_run_position
from beetle_sim.experiments.sweep import read_records


def summary(out: Path) -> str:
    records = [r for f in sorted((out / "records").glob("*.jsonl")) for r in read_records(f)]
    cells = []
    for row in turning_by_run_position(records, kp=None, analysed_only=False):
        groups = {g["group"]: g for g in row["groups"]}
        first, later = groups["first of a run"], groups["third or later"]
        cells.append(
            f"{row['freq_low_hz']}-{row['freq_high_hz']} Hz "
            f"{first['mean_deg']:.0f} / {later['mean_deg']:.0f} deg ({later['n']})"
        )
    e = exclusion_counts(records)
    success = 100.0 * e["successes"] / max(e["analysed"], 1)
    return f"{out}: unilateral {e['unilateral']}, success {success:.1f} %; 1st / 3rd+ of a run: " + "; ".join(cells)


if __name__ == "__main__":
    for folder in sys.argv[1:]:
        print(summary(Path(folder)))
