"""One row per finished sweep folder, for a replicates table (results/calibration_bank14/replicates.md):

    .venv/bin/python tools/replicates_table.py [--means] out/sweep_a out/sweep_b ...

Read from each folder's ``summary.json``: the seeds, the success over analysed trials, the
exclusions, the time-outs (analysed / all), the tracking error at t_update 1.0 by Kp and which
Kp is lowest (issue 12's Done-when 4), Fig. S5A's rise and the Fig. S5B bins smaller late, the
Table S1 bins matched in the Kp 0.5 navigations, and the elytra gain there. Prints markdown;
``--means`` adds a last line with the means over the folders (the seven of ``tools/replicates.sh``),
how many put Kp 0.5 lowest, and how many have their unilateral exclusions in Done-when 3's 15-45.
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


def means(rows: list[list[str]]) -> list[str]:
    """The means row: numbers averaged column by column, the lowest Kp and the bins counted."""
    n = len(rows)

    def mean(col: int) -> str:
        return f"{sum(float(r[col]) for r in rows) / n:.1f}"

    def mean_of_parts(col: int) -> str:
        parts = [[float(v) for v in r[col].split(" / ")] for r in rows]
        return " / ".join(f"{sum(p[k] for p in parts) / n:.1f}" for k in range(len(parts[0])))

    unilateral = [int(r[4]) for r in rows]
    in_band = sum(15 <= u <= 45 for u in unilateral)
    return [
        f"mean of {n}",
        "",
        mean(2),
        mean(3),
        f"{mean(4)} ({in_band}/{n} in 15-45)",
        mean(5),
        "",
        mean_of_parts(7),
        f"Kp 0.5 in {sum(r[8] == 'Kp 0.5' for r in rows)}/{n}",
        f"{sum(float(r[9]) for r in rows) / n:+.1f}",
        "",
        f"{sum(int(r[11].split('/')[0]) for r in rows) / n:.1f}/8",
        mean(12),
    ]


def main() -> None:
    args = sys.argv[1:]
    with_means = "--means" in args
    folders = [Path(a) for a in args if a != "--means"]
    if not folders:
        raise SystemExit(__doc__)
    rows = [row(folder) for folder in folders]
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for r in [*rows, *([means(rows)] if with_means else [])]:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
