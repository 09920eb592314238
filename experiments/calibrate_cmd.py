"""``beetle-sim calibrate``: learn the body's drive map from physics rollouts
(``assets/drive_map.json``); run it before ``beetle-sim fit``."""

from __future__ import annotations

import argparse

from tqdm import tqdm

from beetle_sim.drive_map import calibrate, save_drive_map
from beetle_sim.experiments.options import add_seed, output_file
from beetle_sim.model_files import assets_dir


def register(sub, common: argparse.ArgumentParser) -> None:
    c = sub.add_parser("calibrate", parents=[common], help="learn the drive map from physics (assets/drive_map.json)")
    c.add_argument("--grid-step", type=float, default=0.1, help="spacing of the training drives")
    c.add_argument("--held-out", type=int, default=24, help="held-out rollouts for the error report")
    add_seed(c)
    c.add_argument("--out", type=output_file, default=None, help="file to write (default: the assets file)")
    c.set_defaults(run=run_calibrate)


def run_calibrate(args: argparse.Namespace) -> dict:
    if not 0.02 <= args.grid_step <= 0.5:
        raise ValueError(f"--grid-step must be in [0.02, 0.5], got {args.grid_step}")
    if not 1 <= args.held_out <= 1000:
        raise ValueError(f"--held-out must be in [1, 1000], got {args.held_out}")
    out = args.out or assets_dir() / "drive_map.json"
    with tqdm(desc="calibrate", unit="rollout", disable=None) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        drive_map, report = calibrate(
            grid_step=args.grid_step, held_out=args.held_out, seed=args.seed, progress=progress
        )
    save_drive_map(drive_map, out)
    print(f"drive map learned from {report['training_rollouts']} physics rollouts in {report['wall_s']:.0f} s")
    print(
        f"held-out error over {report['held_out_rollouts']} rollouts: speed RMSE "
        f"{report['held_out_speed_rmse_mm_s']:.2f} mm/s (max {report['held_out_speed_max_abs_mm_s']:.2f}), "
        "yaw RMSE "
        f"{report['held_out_yaw_rmse_deg_s']:.2f} deg/s (max {report['held_out_yaw_max_abs_deg_s']:.2f})"
    )
    print(f"wrote {out}")
    return {"report": report, "path": str(out)}
