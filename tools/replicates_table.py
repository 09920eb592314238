"""One row per finished sweep folder, for a replicates table (results/calibration_bank14/replicates.md):

    .venv/bin/python tools/replicates_table.py out/sweep_a out/sweep_b ...

Read from each folder's ``summary.json``: the seeds, the success over analysed trials, the
exclusions, the time-outs (analysed / all), the tracking error at t_update 1.0 by Kp and which
Kp is lowest (issue 12's Done-when 4), Fig. S5A's rise and the Fig. S5B bins smaller late, the
Table S1 bins matched in the Kp 0.5 navigations, and the elytra gain there. Prints markdown.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

COLUMNS = (
    "--seed",
    "--population-seed",
    "success % (analysed)",
    "analysed",
    "excluded: unilateral",
    "excluded: marker loss",
    "time-outs (analysed / all)",
    "t 1.0 tracking error, Kp 0.25 / 0.5 / 0.75 (mm)",
    "lowest at",
    "Fig. S5A rise (points)",
    "Fig. S5B bins smaller late",
    "Table S1 bins",
    "elytra gain (mm/s)",
)


def row(folder: Path) -> list[str]:
    s = json.loads((folder / "summary.json").read_text())
    t1 = [r for r in s["table_s2"] if r["t_update_s"] == 1.0]
    errors = [r["tracking_error_mm"] for r in t1]
    timeouts = s["outcomes"]["timeout"]
    responses = s["responses"]
    attenuation = responses["session_attenuation"]
    match = responses["table_s1_match"]
    return [
        str(s["config"]["seed"]),
        str(s["config"]["population_seed"]),
        f"{s['overall_success_pct']:.1f}",
        str(s["exclusions"]["analysed"]),
        str(s["exclusions"]["unilateral"]),
        str(s["exclusions"]["marker_loss"]),
        f"{timeouts['analysed']} / {sum(timeouts.values())}",
        " / ".join(f"{v:.1f}" for v in errors),
        f"Kp {t1[errors.index(min(errors))]['kp']:g}",
        f"{attenuation['failure_rise_points']:+.1f}",
        f"{sum(b['late_deg'] < b['early_deg'] for b in attenuation['turning_by_bin'])}/4",
        f"{match['bins_matched']}/{match['bins']}" + (" graded" if match["graded"] else ""),
        f"{responses['elytra_gain_kp_0.5']['mean_mm_s']:.1f}",
    ]


def main() -> None:
    folders = [Path(a) for a in sys.argv[1:]]
    if not folders:
        raise SystemExit(__doc__)
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for folder in folders:
        print("| " + " | ".join(row(folder)) + " |")


if __name__ == "__main__":
    main()
