"""Refit the turning parameters to Table S1 under a profile's failing responses; print the change.

    .venv/bin/python tools/refit_under_profile.py prior
    .venv/bin/python tools/refit_under_profile.py calibrated

The committed fit (``assets/response_fit.json``, ``beetle-sim fit``) has no failing responses.
This refits its turning parameters (the yaw rates at the knots and the gain log-SDs, per
antenna) with the same likelihood, Monte-Carlo beetles, seed and stored realisation curve, but
with the profile's misses, stops and fatigue in the emulation (``beetle_sim.fit``), its
``yaw_rate_scale`` and ``gain_sd_scale`` held at 1. It prints both fits and their ratios: what
the profile's ``gain_sd_scale`` and ``yaw_rate_scale`` would be if Table S1 alone set them.
Nothing is written.
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace

import numpy as np

from beetle_sim.fit import fit_response, fitted_values, stored_realisation
from beetle_sim.model_files import assets_dir
from beetle_sim.profiles import PROFILES
from beetle_sim.response import load_response_params


def main() -> None:
    profile = sys.argv[1] if len(sys.argv) > 1 else "prior"
    if profile not in PROFILES:
        raise SystemExit(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")
    committed = json.loads((assets_dir() / "response_fit.json").read_text())
    report = committed["report"]
    realisation, elytra_realisation = stored_realisation()
    params = replace(load_response_params(profile=profile), yaw_rate_scale=1.0, gain_sd_scale=1.0)
    print(
        f"profile {profile}: antenna_miss_probability {params.antenna_miss_probability:.4g}, "
        f"antenna_stop_probability {params.antenna_stop_probability:.4g}, "
        f"failure_fatigue {params.failure_fatigue:.4g}"
    )
    fitted, refit = fit_response(
        params, None, report["monte_carlo_beetles"], report["seed"], realisation, elytra_realisation
    )
    new, old = fitted_values(fitted), committed["fitted"]
    before, after = report["negative_log_likelihood"], refit["negative_log_likelihood"]
    print(f"negative log-likelihood: committed fit {before:.2f}, refit {after:.2f}")
    for side, k in (("left", 0), ("right", 1)):
        rates = np.array(new["yaw_rate_deg_s"][k]) / np.array(old["yaw_rate_deg_s"][k])
        print(
            f"{side}: gain log-SD {old['gain_log_sd'][k]:.3f} -> {new['gain_log_sd'][k]:.3f} "
            f"(x {new['gain_log_sd'][k] / old['gain_log_sd'][k]:.2f}); yaw rates x "
            + " / ".join(f"{r:.2f}" for r in rates)
        )
    for cell in refit["cells"]:
        print(
            f"  {cell['side']:>5} {cell['freq_low_hz']}-{cell['freq_high_hz']} Hz: refit {cell['fit_mean_deg']:6.1f} "
            f"± {cell['fit_sd_deg']:4.1f}, paper {cell['paper_mean_deg']:6.1f} ± {cell['paper_sd_deg']:4.1f}"
        )


if __name__ == "__main__":
    main()
