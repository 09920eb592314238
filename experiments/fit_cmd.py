"""``beetle-sim fit``: regenerate the fitted response model.

It fits the response model to Table S1 and the response figures, with the body's
realisation measured through the drive map (``assets/response_fit.json``). Run ``beetle-sim calibrate`` first.
"""

from __future__ import annotations

import argparse
import json

from beetle_sim.drive_map import load_drive_map
from beetle_sim.experiments.options import MAX_MONTE_CARLO_BEETLES, add_seed, add_workers, executor, output_file
from beetle_sim.fit import MEASURES, fit_with_physics, fitted_values
from beetle_sim.model_files import FIT_FILES, assets_dir


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "fit",
        parents=[common],
        help="fit the response model to Table S1 (assets/response_fit.json; --measure captured: its _captured twin)",
    )
    p.add_argument("--beetles", type=int, default=400, help="Monte-Carlo beetles of the likelihood")
    p.add_argument("--physics-beetles", type=int, default=48, help="beetles of the physics realisation stage")
    p.add_argument(
        "--measure",
        choices=MEASURES,
        default="true",
        help="read the physics stage's responses from the body's true poses (assets/response_fit.json, the s1 "
        "profile's fit) or through the default motion capture's filtered trajectory, as the paper measured Table S1 "
        "and Fig. 1F (2.5; assets/response_fit_captured.json, the fit the prior and calibrated profiles build on); "
        "a new fit changes every profile built on it, so the calibration's bank must be simulated again",
    )
    add_seed(p)
    add_workers(p)
    p.add_argument("--out", type=output_file, default=None, help="file to write (default: the measure's assets file)")
    p.set_defaults(run=run_fit)


def run_fit(args: argparse.Namespace) -> dict:
    for name, low, high in (("beetles", 10, MAX_MONTE_CARLO_BEETLES), ("physics_beetles", 1, 10_000)):
        if not low <= getattr(args, name) <= high:
            raise ValueError(f"--{name.replace('_', '-')} must be in [{low}, {high}], got {getattr(args, name)}")
    out = args.out or assets_dir() / FIT_FILES[MEASURES.index(args.measure)]
    with executor(args) as ex:
        params, report = fit_with_physics(
            load_drive_map(),
            beetles=args.beetles,
            physics_beetles=args.physics_beetles,
            seed=args.seed,
            executor=ex,
            measure=args.measure,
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
    print(f"physics stage read from the {'true poses' if args.measure == 'true' else 'motion capture'}")
    print(f"wrote {out}")
    return {"fitted": fitted_values(params), "report": report, "path": str(out)}
