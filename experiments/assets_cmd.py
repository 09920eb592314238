"""``beetle-sim build-assets``: regenerate the committed MJCF exports from the builder."""

from __future__ import annotations

import argparse

from beetle_sim.experiments.options import output_folder
from beetle_sim.model_files import write_assets


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("build-assets", parents=[common], help="rewrite assets/beetle.xml and assets/scene.xml")
    p.add_argument("--out", type=output_folder, default=None, help="folder to write to (default: the assets folder)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> dict:
    paths = write_assets(args.out)
    for path in paths:
        print(f"wrote {path}")
    return {"written": [str(p) for p in paths]}
