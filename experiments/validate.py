"""``beetle-sim validate-reduced``: the reduced backend against the physics, on the same beetles.

Two checks, each run on both backends with the same beetles (``--profile``, and ``--set`` for a
region of the parameters a profile does not sit in, such as a calibration bank's), seeds and
protocol:

1. the replication sweep with the paper's P-controller (all nine Kp x t_update pairs): success
   rate over analysed trials within ``SUCCESS_TOLERANCE_PP`` percentage points, overall and per
   t_update, the mean tracking error of successful trials within ``TRACKING_TOLERANCE``, and two
   measures the behaviour calibration fits on the reduced backend: the unilateral exclusions
   within two binomial standard errors of a difference of two counts
   (``unilateral_tolerance``), and the mean turning angle of the analysed Kp 0.5 navigations
   (Table S1 as the paper measured it, pooled) within ``NAVIGATION_TURN_TOLERANCE``;
2. the Table S1 characterisation: every cell's mean turning angle within
   ``TABLE_S1_MEAN_TOLERANCE_DEG`` of the physics one and its SD within ``TABLE_S1_SD_TOLERANCE``,
   and the elytra speed gain within ``ELYTRA_TOLERANCE``.

The tolerances are the precision the experiment itself has: with ~25 analysed trials per
t_update and ~75 per sweep, a success rate carries 5-9 points of binomial error; Table S1's
own acceptance band is ±2.5° and ±35 % (issue 3).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from beetle_sim import jsonio
from beetle_sim.beetle import make_beetle
from beetle_sim.characterization import CharacterizationProtocol, run_characterization
from beetle_sim.experiments.comparison import summarize
from beetle_sim.experiments.options import (
    add_profile,
    add_seed,
    add_set,
    add_workers,
    bounded_int,
    executor,
    output_folder,
    parse_set,
)
from beetle_sim.experiments.protocol import T_UPDATES, SweepConfig
from beetle_sim.experiments.responses import TABLE_S1_KP, navigation_turn
from beetle_sim.experiments.sweep import one_sweep
from beetle_sim.profiles import model_params

SUCCESS_TOLERANCE_PP = 10.0
"""Overall success rates within 10 points; per t_update 15 (fewer trials)."""
SUCCESS_TOLERANCE_PER_T_PP = 15.0
TRACKING_TOLERANCE = 0.25
"""Mean tracking error within 25 % of the physics one."""
NAVIGATION_TURN_TOLERANCE = 0.10
"""Pooled over ~1,500 stimuli per backend (SD ~15 deg): ~3 % of sampling error on each mean."""
TABLE_S1_MEAN_TOLERANCE_DEG = 2.5
TABLE_S1_SD_TOLERANCE = 0.35
ELYTRA_TOLERANCE = 0.20


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("validate-reduced", parents=[common], help="the reduced backend against the physics")
    p.add_argument(
        "--beetles", type=int, default=SweepConfig.beetles, help=f"sweep beetles ({SweepConfig.trials} trials each)"
    )
    p.add_argument(
        "--characterize-beetles",
        type=bounded_int(*CharacterizationProtocol.LIMITS["beetles"]),
        default=CharacterizationProtocol().beetles,
    )
    add_workers(p)
    add_seed(p)
    add_profile(p)
    add_set(p)
    p.add_argument("--out", type=output_folder, default=Path("out/validate_reduced"))
    p.set_defaults(run=run)


def _check(name: str, physics: float, reduced: float, holds: bool, target: str) -> dict:
    return {"check": name, "physics": physics, "reduced": reduced, "holds": bool(holds), "target": target}


def sweep_checks(physics: list[dict], reduced: list[dict]) -> list[dict]:
    p, r = summarize(physics, uses_kp=False), summarize(reduced, uses_kp=False)
    checks = []
    for key in ("all", *(str(t) for t in T_UPDATES)):
        tol = SUCCESS_TOLERANCE_PP if key == "all" else SUCCESS_TOLERANCE_PER_T_PP
        a, b = p[key]["success_rate_pct"], r[key]["success_rate_pct"]
        where = "overall" if key == "all" else f"t_update {key} s"
        checks.append(_check(f"success rate % ({where})", a, b, abs(a - b) <= tol, f"within {tol:g} points"))
    a, b = p["all"]["tracking_error_mm"], r["all"]["tracking_error_mm"]
    checks.append(
        _check(
            "tracking error mm (overall)",
            a,
            b,
            abs(b / a - 1) <= TRACKING_TOLERANCE,
            f"within {100 * TRACKING_TOLERANCE:.0f} %",
        )
    )
    a, b = (sum(rec["exclusion"] == "unilateral" for rec in records) for records in (physics, reduced))
    tol = unilateral_tolerance(a, len(physics))
    checks.append(_check("unilateral exclusions (trials)", a, b, abs(a - b) <= tol, f"within {tol:.0f} trials"))
    a, b = navigation_turn(physics), navigation_turn(reduced)
    checks.append(
        _check(
            f"turning angle deg, analysed Kp {TABLE_S1_KP:g} navigations",
            a,
            b,
            abs(b / a - 1) <= NAVIGATION_TURN_TOLERANCE,
            f"within {100 * NAVIGATION_TURN_TOLERANCE:.0f} %",
        )
    )
    return checks


def unilateral_tolerance(count: int, trials: int) -> float:
    """Two standard errors of the difference of two binomial counts at the physics' rate (at
    least one trial)."""
    p = count / trials
    return max(1.0, 2.0 * float(np.sqrt(2.0 * trials * p * (1.0 - p))))


def characterization_checks(physics: dict, reduced: dict) -> list[dict]:
    checks = []
    for a, b in zip(physics["table_s1"], reduced["table_s1"], strict=True):
        cell = f"{a['side']} {a['freq_low_hz']}-{a['freq_high_hz']} Hz"
        checks.append(
            _check(
                f"Table S1 mean deg ({cell})",
                a["mean_deg"],
                b["mean_deg"],
                abs(a["mean_deg"] - b["mean_deg"]) <= TABLE_S1_MEAN_TOLERANCE_DEG,
                f"within {TABLE_S1_MEAN_TOLERANCE_DEG:g} deg",
            )
        )
        checks.append(
            _check(
                f"Table S1 SD deg ({cell})",
                a["sd_deg"],
                b["sd_deg"],
                abs(b["sd_deg"] / a["sd_deg"] - 1) <= TABLE_S1_SD_TOLERANCE,
                f"within {100 * TABLE_S1_SD_TOLERANCE:.0f} %",
            )
        )
    a, b = physics["elytra_gain_mm_s"], reduced["elytra_gain_mm_s"]
    checks.append(
        _check(
            "elytra speed gain mm/s", a, b, abs(b / a - 1) <= ELYTRA_TOLERANCE, f"within {100 * ELYTRA_TOLERANCE:.0f} %"
        )
    )
    return checks


def characterize(backend: str, beetles: int, seed: int, ex, profile: str = "s1", overrides: dict | None = None) -> dict:
    """The Table S1 characterisation of ``profile`` (with ``overrides``) on ``backend``."""
    protocol = CharacterizationProtocol(beetles=beetles)
    started = time.perf_counter()
    beetle = make_beetle(backend, 0, model_params(profile, overrides)[0])
    result = run_characterization(protocol, beetle, 0, seed, ex)
    return {
        "table_s1": result.table_s1(protocol.outlier_sd),
        "elytra_gain_mm_s": float(np.mean(result.elytra_gain_mm_s)),
        "simulated_s": result.simulated_s,
        "wall_s": time.perf_counter() - started,
    }


def validation_md(checks: list[dict], timing: dict, profile: str = "s1", overrides: dict | None = None) -> str:
    passed = sum(c["holds"] for c in checks)
    settings = [f"{k}={v:g}" for k, v in (overrides or {}).items()]
    changed = "".join(f" --set {s}" for s in settings)
    beetles = f"profile `{profile}`" + (f" with {' '.join(settings)}" if settings else "")
    lines = [
        "# The reduced backend against the physics",
        "",
        f"{passed} of {len(checks)} checks hold. Same beetles ({beetles}), seeds and protocols on "
        f"both backends (`beetle-sim validate-reduced --profile {profile}{changed}`); tolerances are in "
        "`experiments/validate.py`.",
        "",
        "| Check | physics | reduced | target | holds |",
        "|---|---|---|---|---|",
    ]
    for c in checks:
        lines.append(
            f"| {c['check']} | {c['physics']:.2f} | {c['reduced']:.2f} | {c['target']} | "
            f"{'yes' if c['holds'] else '**no**'} |"
        )
    lines += [
        "",
        "| Run | physics wall s | reduced wall s | simulated s per wall s (physics / reduced) |",
        "|---|---|---|---|",
    ]
    for name, t in timing.items():
        lines.append(
            f"| {name} | {t['physics_wall_s']:.1f} | {t['reduced_wall_s']:.1f} | "
            f"{t['physics_rtf']:.0f} / {t['reduced_rtf']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> dict:
    overrides = parse_set(args.set, args.profile)  # checked before anything runs
    with executor(args) as ex:
        return _run(args, ex, overrides)


def _run(args: argparse.Namespace, ex, overrides: dict) -> dict:
    sweeps, timing = {}, {}
    for backend in ("physics", "reduced"):
        config = SweepConfig(
            beetles=args.beetles, seed=args.seed, backend=backend, profile=args.profile, response_overrides=overrides
        )
        started = time.perf_counter()
        records, info = one_sweep(config, args.out / f"sweep_{backend}", ex)
        sweeps[backend] = records
        timing.setdefault("P-controller sweep", {})[f"{backend}_wall_s"] = time.perf_counter() - started
        timing["P-controller sweep"][f"{backend}_rtf"] = info["simulated_per_wall_s"]
    chars = {
        b: characterize(b, args.characterize_beetles, args.seed, ex, args.profile, overrides)
        for b in ("physics", "reduced")
    }
    timing["Table S1 characterisation"] = {
        **{f"{b}_wall_s": c["wall_s"] for b, c in chars.items()},
        **{f"{b}_rtf": c["simulated_s"] / c["wall_s"] for b, c in chars.items()},
    }
    checks = sweep_checks(sweeps["physics"], sweeps["reduced"])
    checks += characterization_checks(chars["physics"], chars["reduced"])
    args.out.mkdir(parents=True, exist_ok=True)
    text = validation_md(checks, timing, args.profile, overrides)
    (args.out / "validation.md").write_text(text)
    result = {
        "checks": checks,
        "passed": sum(c["holds"] for c in checks),
        "total": len(checks),
        "all_hold": all(c["holds"] for c in checks),
        "profile": args.profile,
        "overrides": overrides,
        "timing": timing,
    }
    (args.out / "validation.json").write_text(jsonio.dumps(result, indent=1) + "\n")
    print(text)
    print(f"wrote {args.out}/validation.md and validation.json")
    return result
