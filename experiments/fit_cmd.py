"""``beetle-sim fit`` and ``beetle-sim calibrate``: regenerate the fitted assets they own.

``calibrate`` learns the body's drive map from physics rollouts (``assets/drive_map.json``);
``fit`` fits the response model to Table S1 and the response figures, with the body's
realisation measured through that map (``assets/response_fit.json``). Run calibrate first.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tqdm import tqdm

from beetle_sim.drive_map import calibrate, load_drive_map, save_drive_map
from beetle_sim.fit import fit_with_physics, fitted_values
from beetle_sim.model_files import assets_dir


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("fit", parents=[common], help="fit the response model to Table S1 (assets/response_fit.json)")
    p.add_argument("--beetles", type=int, default=400, help="Monte-Carlo beetles of the likelihood")
    p.add_argument("--physics-beetles", type=int, default=48, help="beetles of the physics realisation stage")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2, help="processes for the physics stage")
    p.add_argument("--out", type=Path, default=None, help="file to write (default: the assets file)")
    p.set_defaults(run=run_fit)

    c = sub.add_parser("calibrate", parents=[common], help="learn the drive map from physics (assets/drive_map.json)")
    c.add_argument("--grid-step", type=float, default=0.1, help="spacing of the training drives")
    c.add_argument("--held-out", type=int, default=24, help="held-out rollouts for the error report")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", type=Path, default=None, help="file to write (default: the assets file)")
    c.set_defaults(run=run_calibrate)


def run_fit(args: argparse.Namespace) -> dict:
    for name, low in (("beetles", 10), ("physics_beetles", 1), ("workers", 1)):
        if getattr(args, name) < low:
            raise ValueError(f"--{name.replace('_', '-')} must be >= {low}, got {getattr(args, name)}")
    out = args.out or assets_dir() / "response_fit.json"
    params, report = fit_with_physics(
        load_drive_map(),
        beetles=args.beetles,
        physics_beetles=args.physics_beetles,
        seed=args.seed,
        workers=args.workers,
    )
    out.write_text(json.dumps({"fitted": fitted_values(params), "report": report}, indent=1) + "\n")
    print("fit to Table S1 (simulated method of moments; see beetle_sim/fit.py for the likelihood)")
    print(f"{'antenna':<8}{'bin (Hz)':>9}{'fit mean':>10}{'paper':>8}{'fit SD':>9}{'paper':>8}")
    for c in report["cells"]:
        print(
            f"{c['side']:<8}{c['freq_low_hz']:>5}-{c['freq_high_hz']:<3}{c['fit_mean_deg']:>10.2f}"
            f"{c['paper_mean_deg']:>8.2f}{c['fit_sd_deg']:>9.2f}{c['paper_sd_deg']:>8.2f}"
        )
    print(f"negative log-likelihood {report['negative_log_likelihood']:.2f} (8 cells x mean, SD)")
    print(f"rise time constant {1000 * report['rise_tau_s']:.1f} ms (95 % at ~100 ms, Fig. 1D)")
    print(f"elytra gain {report['elytra_gain_mm_s']:.1f} mm/s (mean +40 mm/s in the speed window, Fig. 1F)")
    curve = report["realisation"]
    a, b, c = curve["coefficients"]
    print(
        f"body realisation: physics = {a:.3f} x + {b:.2e} x|x| + {c:.2e} x^3 of the commanded angle x "
        f"(scatter {curve['residual_sd_deg']:.2f} deg); elytra gain ratio {report['elytra_realisation']:.3f}"
    )
    print(f"wrote {out}")
    return {"fitted": fitted_values(params), "report": report, "path": str(out)}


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
