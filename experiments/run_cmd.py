"""``beetle-sim run``: one navigation trial, its metrics and a trajectory plot."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from beetle_sim import jsonio
from beetle_sim.envs.task import T_UPDATE_RANGE_S
from beetle_sim.experiments import figures
from beetle_sim.experiments.options import (
    MAX_BEETLE_ID,
    add_backend,
    add_controller_settings,
    add_profile,
    add_seed,
    bounded_float,
    bounded_int,
    output_folder,
)
from beetle_sim.experiments.plotting import pyplot, save
from beetle_sim.experiments.protocol import SweepConfig, TrialBatch, TrialSpec


def register(sub, common: argparse.ArgumentParser) -> None:
    r = sub.add_parser("run", parents=[common], help="one navigation trial, its metrics and a trajectory plot")
    r.add_argument("--controller", default="pcontroller")
    r.add_argument("--kp", type=float, default=0.5)
    r.add_argument("--t-update", type=bounded_float(*T_UPDATE_RANGE_S), default=1.0, help="seconds between decisions")
    r.add_argument("--beetle-id", type=bounded_int(0, MAX_BEETLE_ID), default=0)
    add_seed(r)
    r.add_argument("--reverse", action="store_true", help="run from the destination to the origin")
    r.add_argument("--policy", default="", help="a trusted stable-baselines3 .zip, for --controller policy")
    add_controller_settings(r)
    add_backend(r)
    add_profile(r)
    r.add_argument("--out", type=output_folder, default=Path("out/run"))
    r.set_defaults(run=run_trial_cmd)


def run_trial_cmd(args: argparse.Namespace) -> dict:
    import numpy as np

    if not 0 < args.kp <= 10:  # also refuses NaN
        raise ValueError(f"--kp must be in (0, 10], got {args.kp}")
    config = SweepConfig(
        beetles=args.beetle_id + 1,
        trials=1,
        controller=args.controller,
        seed=args.seed,
        lookahead_mm=args.lookahead_mm,
        steer_threshold_deg=args.steer_threshold_deg,
        backend=args.backend,
        policy=args.policy,
        profile=args.profile,
    )
    batch = TrialBatch(config)
    seed = int(np.random.SeedSequence([args.seed, args.beetle_id, 0]).generate_state(1)[0])
    spec = TrialSpec(args.beetle_id, 0, args.kp, args.t_update, args.reverse, seed)
    started = time.perf_counter()
    try:
        record = batch.run_one(spec)
    finally:
        batch.close()
    wall = time.perf_counter() - started
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "trial.json").write_text(jsonio.dumps(record) + "\n")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    xy = np.asarray(record["trajectory_xy"])
    ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=1.2, label="beetle (filtered)")
    path = batch.path(spec)
    figures.draw_path(ax, path)
    for centre, color in ((path.origin_mm, "tab:green"), (path.destination_mm, "tab:red")):
        ax.add_patch(plt.Circle(centre, 40.0, color=color, alpha=0.3))
    ax.set_title(
        f"{args.controller}, Kp {args.kp}, t_update {args.t_update} s, beetle {args.beetle_id}: "
        f"{record['outcome']} in {record['navigation_time_s']:.1f} s",
        fontsize=10,
    )
    ax.legend(fontsize=8)
    save(fig, args.out / "trajectory.png", dpi=120)
    print(
        f"beetle {args.beetle_id}: {record['outcome']} in {record['navigation_time_s']:.1f} s, tracking error "
        f"{record['tracking_error_mm']:.2f} mm, {record['control_effort']} stimuli "
        f"({wall:.1f} s wall); wrote {args.out}/trajectory.png and trial.json"
    )
    return {
        "success": record["success"],
        "outcome": record["outcome"],
        "tracking_error_mm": record["tracking_error_mm"],
        "navigation_time_s": record["navigation_time_s"],
        "control_effort": record["control_effort"],
        "excluded": record["excluded"],
        "lost_frame_fraction": record["lost_frame_fraction"],
        "trajectory_png": str(args.out / "trajectory.png"),
    }
