"""``beetle-sim compare``: controllers side by side, from sweep or evaluate folders."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from beetle_sim.experiments.comparison import compare
from beetle_sim.experiments.options import output_folder
from beetle_sim.experiments.report import compare_md


def register(sub, common: argparse.ArgumentParser) -> None:
    c = sub.add_parser("compare", parents=[common], help="controllers side by side, from sweep/evaluate folders")
    c.add_argument("dirs", type=Path, nargs="+", help="sweep or evaluate output folders; the first is the reference")
    c.add_argument("--kp", type=float, default=None, help="keep only this Kp's trials of controllers that use Kp")
    c.add_argument("--out", type=output_folder, default=Path("out/compare"))
    c.set_defaults(run=run_compare)


def run_compare(args: argparse.Namespace) -> dict:
    if len(args.dirs) < 2:
        raise ValueError("compare needs at least two folders")
    if args.kp is not None and not 0 < args.kp <= 10:  # also refuses NaN
        raise ValueError(f"--kp must be in (0, 10], got {args.kp}")
    rows = compare(args.dirs, args.kp)
    args.out.mkdir(parents=True, exist_ok=True)
    text = compare_md(rows)
    (args.out / "compare.md").write_text(text)
    with (args.out / "compare.csv").open("w", newline="") as f:
        names = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
        writer = csv.DictWriter(f, fieldnames=names)
        writer.writeheader()
        writer.writerows(rows)
    print(text)
    print(f"wrote {args.out}/compare.md and compare.csv")
    return {"rows": rows}
