"""``beetle-sim walk``: free walking at a constant descending drive; trajectory CSV and a plot."""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from beetle_sim.body import Arena, SimOptions
from beetle_sim.experiments.options import add_seed, output_folder
from beetle_sim.experiments.plotting import draw_sheet, pyplot, save
from beetle_sim.gait import Drive
from beetle_sim.walker import Pose, Walker, summarize, window_speed

SAMPLE_HZ = 100.0
"""Trajectory rows per second: the paper's motion-capture rate (2.4)."""


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("walk", parents=[common], help="walk the beetle at a constant drive")
    p.add_argument("--seconds", type=float, default=20.0, help="simulated time, s (default 20)")
    p.add_argument("--forward", type=float, default=Drive().forward, help="forward drive in [-1, 1]")
    p.add_argument("--turn", type=float, default=Drive().turn, help="turn drive in [-1, 1], + = left")
    add_seed(p, help="perturbs the CPG's starting phases")
    p.add_argument("--out", type=output_folder, default=Path("out/walk"), help="output folder")
    p.add_argument(
        "--timestep",
        type=float,
        default=SimOptions().timestep_s,
        help="physics timestep, s (for convergence checks; default the chosen one)",
    )
    p.set_defaults(run=run)


def resample(pose: Pose, rate_hz: float = SAMPLE_HZ) -> Pose:
    """Every physics step's pose thinned to ``rate_hz`` (the step must divide the period)."""
    dt = float(pose.time_s[1] - pose.time_s[0])
    every = max(1, round(1.0 / (rate_hz * dt)))
    return Pose(*(getattr(pose, f)[every - 1 :: every] for f in Pose.__dataclass_fields__))


def write_csv(pose: Pose, path: Path) -> None:
    speed = window_speed(pose.time_s, pose.x_mm, pose.y_mm)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["time_s", "x_mm", "y_mm", "heading_deg", "speed_mm_s"])
        for row in zip(pose.time_s, pose.x_mm, pose.y_mm, np.degrees(pose.heading_rad), speed, strict=True):
            writer.writerow([f"{row[0]:.3f}", f"{row[1]:.3f}", f"{row[2]:.3f}", f"{row[3]:.3f}", f"{row[4]:.3f}"])


def plot_path(pose: Pose, path: Path, title: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    draw_sheet(ax, label="Styrofoam sheet", lw=1)
    ax.plot(pose.x_mm, pose.y_mm, color="tab:blue", lw=1.2, label="thorax path")
    ax.plot(pose.x_mm[0], pose.y_mm[0], "o", color="tab:green", label="start")
    ax.plot(pose.x_mm[-1], pose.y_mm[-1], "s", color="tab:red", label="end")
    span = max(np.ptp(pose.x_mm), np.ptp(pose.y_mm), 40.0) / 2 + 15.0
    cx, cy = (pose.x_mm.max() + pose.x_mm.min()) / 2, (pose.y_mm.max() + pose.y_mm.min()) / 2
    ax.set_xlim(cx - 1.6 * span, cx + 1.6 * span)
    ax.set_ylim(cy - span, cy + span)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    save(fig, path, dpi=120)


def run(args: argparse.Namespace) -> dict:
    if not (isinstance(args.seconds, float) and math.isfinite(args.seconds) and 0.1 <= args.seconds <= 3600):
        raise ValueError(f"--seconds must be in [0.1, 3600], got {args.seconds!r}")
    drive = Drive(args.forward, args.turn)
    try:
        options = SimOptions(timestep_s=args.timestep)
    except ValueError as err:
        raise ValueError(f"--timestep: {err}") from None
    walker = Walker(options=options)
    walker.reset(seed=args.seed)
    pose = walker.walk(args.seconds, drive.forward, drive.turn)
    if walker.unstable:  # a blow-up is never a result
        raise ValueError(
            f"the physics went unstable after {pose.time_s[-1]:.2f} s (--timestep {args.timestep:g}, drive "
            f"{drive.forward:g}, {drive.turn:g}); nothing was written"
        )
    stats = summarize(pose)
    arena = Arena()
    left_floor = bool(np.any(np.abs(pose.x_mm) > arena.length_mm / 2) or np.any(np.abs(pose.y_mm) > arena.width_mm / 2))

    args.out.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = args.out / "trajectory.csv", args.out / "path.png"
    sampled = resample(pose)
    write_csv(sampled, csv_path)
    plot_path(
        sampled,
        png_path,
        f"{args.seconds:g} s at forward {drive.forward:g}, turn {drive.turn:g} (seed {args.seed}): "
        f"{stats['mean_speed_mm_s']:.1f} mm/s",
    )
    print(
        f"walked {stats['distance_mm']:.0f} mm in {args.seconds:g} s: mean speed "
        f"{stats['mean_speed_mm_s']:.1f} mm/s, heading change {stats['heading_drift_deg_per_s']:+.2f} deg/s"
    )
    print(f"wrote {csv_path} and {png_path}")
    return {
        **stats,
        "seconds": args.seconds,
        "forward": drive.forward,
        "turn": drive.turn,
        "seed": args.seed,
        "timestep_s": args.timestep,
        "left_floor": left_floor,
        "unstable": walker.unstable,
        "trajectory_csv": str(csv_path),
        "plot_png": str(png_path),
    }
