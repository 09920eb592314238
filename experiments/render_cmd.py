"""``beetle-sim render``: one trial of the sine-path task as an MP4 (headless, MUJOCO_GL=egl)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from beetle_sim.envs.task import MAX_TIME_RANGE_S, T_UPDATE_RANGE_S
from beetle_sim.experiments.options import (
    MAX_BEETLE_ID,
    add_controller_settings,
    add_profile,
    add_seed,
    bounded_float,
    bounded_int,
    output_file,
)

CONTROLLERS = ("pcontroller", "none", "random")


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("render", parents=[common], help="record one trial of the sine-path task as MP4")
    p.add_argument("--out", type=output_file, default=Path("out/trial.mp4"), help="video file to write")
    p.add_argument("--controller", default="none", help=f"one of {', '.join(CONTROLLERS)} (pcontroller: Kp 0.5)")
    p.add_argument("--beetle-id", type=bounded_int(0, MAX_BEETLE_ID), default=0)
    add_seed(p)
    add_profile(p)
    p.add_argument("--t-update", type=bounded_float(*T_UPDATE_RANGE_S), default=1.0, help="seconds between decisions")
    p.add_argument("--max-time", type=bounded_float(*MAX_TIME_RANGE_S), default=300.0, help="trial time limit, s")
    p.add_argument("--fps", type=bounded_int(1, 120), default=20)
    add_controller_settings(p)
    p.set_defaults(run=run)


def make_policy(name: str, env, seed: int, **settings):
    """A policy ``obs -> action`` for the named controller (``settings``: the P-controller's
    ``lookahead_mm`` and ``threshold_deg``, its defaults if not given)."""
    if name == "pcontroller":
        from beetle_sim.controllers import PController

        controller = PController(env.path, kp=0.5, **settings)
        controller.reset()
        return controller.act
    if name == "none":
        none = 0 if env.action_type == "discrete" else np.zeros(2, dtype=np.float32)
        return lambda obs: none
    if name == "random":
        space = env.action_space
        space.seed(seed)
        return lambda obs: space.sample()
    raise ValueError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")


def run(args: argparse.Namespace) -> dict:
    from beetle_sim.envs.render import record_mp4
    from beetle_sim.envs.sine_path import SinePathEnv

    if args.out.suffix.lower() != ".mp4":
        raise ValueError(f"--out must name an .mp4 file, got {str(args.out)!r}")
    if args.controller not in CONTROLLERS:
        raise ValueError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {args.controller!r}")
    action_type = "continuous" if args.controller == "pcontroller" else "discrete"
    env = SinePathEnv(
        t_update=args.t_update,
        max_time_s=args.max_time,
        render_mode="rgb_array",
        action_type=action_type,
        profile=args.profile,
    )
    settings = {"lookahead_mm": args.lookahead_mm, "threshold_deg": args.steer_threshold_deg}
    policy = make_policy(args.controller, env, args.seed, **settings)
    result = record_mp4(env, policy, args.out, fps=args.fps, seed=args.seed, options={"beetle_id": args.beetle_id})
    env.close()
    print(
        f"beetle {args.beetle_id}, controller {args.controller}: {result['outcome']} after "
        f"{result['navigation_time_s']:.1f} s ({result['steps']} steps); wrote {args.out}"
    )
    return {**result, "controller": args.controller, "beetle_id": args.beetle_id, "seed": args.seed}
