"""``beetle-sim sweep`` (the replication experiment) and ``beetle-sim run`` (one trial)."""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import fields, replace
from pathlib import Path

from tqdm import tqdm

from beetle_sim.experiments import analysis, figures, report
from beetle_sim.experiments.plotting import pyplot, save
from beetle_sim.experiments.protocol import SweepConfig, TrialRunner, TrialSpec
from beetle_sim.experiments.sweep import run_sweep
from beetle_sim.response import ResponseParams


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("sweep", parents=[common], help="the paper's Kp x t_update experiment, Table S2 and figures")
    p.add_argument("--beetles", type=int, default=SweepConfig.beetles)
    p.add_argument("--trials", type=int, default=SweepConfig.trials, help="trials per beetle")
    p.add_argument("--controller", default="pcontroller", help="pcontroller, fixed, none or random")
    p.add_argument("--fixed-hz", type=float, default=25.0, help="frequency of the fixed-stimulus baseline")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0, help="the trials' randomness (design order, noise, starts)")
    p.add_argument(
        "--population-seed", type=int, default=0, help="which beetles: their individual traits (default population 0)"
    )
    p.add_argument("--backend", default="physics", help="physics (default) or reduced (planar kinematics)")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="PARAM=V1,V2",
        help="sensitivity: rerun the sweep with a response parameter set to each value",
    )
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(run=run_sweep_cmd)

    r = sub.add_parser("run", parents=[common], help="one navigation trial, its metrics and a trajectory plot")
    r.add_argument("--controller", default="pcontroller")
    r.add_argument("--kp", type=float, default=0.5)
    r.add_argument("--t-update", type=float, default=1.0)
    r.add_argument("--beetle-id", type=int, default=0)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--reverse", action="store_true", help="run from the destination to the origin")
    r.add_argument("--policy", default="", help="a trusted stable-baselines3 .zip, for --controller policy")
    r.add_argument("--backend", default="physics", help="physics (default) or reduced")
    r.add_argument("--out", type=Path, default=Path("out/run"))
    r.set_defaults(run=run_trial_cmd)


def parse_vary(items: list[str], flag: str = "--vary") -> list[tuple[str, list[float]]]:
    """``PARAM=V1,V2,...`` items of a response-parameter option (errors name ``flag``)."""
    names = {f.name for f in fields(ResponseParams)}
    out = []
    for item in items:
        if "=" not in item:
            raise ValueError(f"{flag} must be PARAM=V1,V2,..., got {item!r}")
        name, values = item.split("=", 1)
        if name not in names:
            raise ValueError(f"{flag} parameter must be a ResponseParams field, got {name!r}")
        try:
            out.append((name, [float(v) for v in values.split(",") if v]))
        except ValueError as err:
            raise ValueError(f"{flag} values must be numbers, got {values!r}") from err
    return out


def analyse(records: list[dict], config: SweepConfig, out: Path, sweep_info: dict) -> dict:
    """Write table_s2.csv, comparison.md, report.md and the figures into ``out``."""
    rows = analysis.table_s2(records)
    stats = analysis.statistics(records)
    freq = analysis.frequency_summary(records)
    checks = analysis.findings(records, rows, freq)
    exclusions = analysis.exclusion_counts(records)
    outcomes = analysis.outcome_counts(records)
    analysis.write_table_s2(rows, out / "table_s2.csv")
    (out / "comparison.md").write_text(report.comparison_md(rows))
    figs = figures.all_figures(records, rows, stats, out)
    sweep_info = {**sweep_info, "discussion": report.discussion(rows, checks, records, exclusions, outcomes)}
    (out / "report.md").write_text(
        report.report_md(config.to_dict(), rows, stats, freq, checks, exclusions, figs, sweep_info, outcomes)
    )
    overall = 100.0 * exclusions["successes"] / max(exclusions["analysed"], 1)
    return {
        "table_s2": rows,
        "statistics": stats,
        "frequencies": {str(k): v for k, v in freq.items()},
        "findings": checks,
        "exclusions": exclusions,
        "outcomes": outcomes,
        "overall_success_pct": overall,
        "figures": [str(f) for f in figs],
    }


def one_sweep(config: SweepConfig, out: Path, workers: int) -> tuple[list[dict], dict]:
    total = config.beetles * config.trials
    started = time.perf_counter()
    with tqdm(total=total, desc=f"sweep {out.name}", unit="trial", disable=None) as bar:
        records = run_sweep(config, out, workers=workers, progress=bar.update)
    wall = time.perf_counter() - started
    simulated = sum(r["navigation_time_s"] for r in records)
    compute = sum(r["wall_s"] for r in records)
    return records, {
        "trials": len(records),
        "wall_s": wall,
        "simulated_s": simulated,
        "workers": workers,
        "trial_compute_s": compute,
        "simulated_per_compute_s": simulated / max(compute, 1e-9),
    }


def run_sweep_cmd(args: argparse.Namespace) -> dict:
    if not 1 <= args.workers <= 64:
        raise ValueError(f"--workers must be in [1, 64], got {args.workers}")
    config = SweepConfig(
        beetles=args.beetles,
        trials=args.trials,
        controller=args.controller,
        seed=args.seed,
        population_seed=args.population_seed,
        fixed_hz=args.fixed_hz,
        backend=args.backend,
    )
    records, info = one_sweep(config, args.out, args.workers)
    result = analyse(records, config, args.out, info)
    print(
        f"{info['trials']} trials: this run took {info['wall_s']:.0f} s on {info['workers']} workers; the trials' own "
        f"compute {info['trial_compute_s']:.0f} s ({info['simulated_per_compute_s']:.0f} simulated s per second per "
        f"worker); overall success {result['overall_success_pct']:.1f} % "
        f"({result['exclusions']['successes']}/{result['exclusions']['analysed']} analysed)"
    )
    for c in result["findings"]:
        print(f"  [{'x' if c['holds'] else ' '}] {c['finding']}: {c['simulated']}")
    print(f"wrote {args.out}/table_s2.csv, comparison.md, report.md and {len(result['figures'])} figures")
    result.update({**info, "config": config.to_dict()})

    sensitivity = []
    for name, values in parse_vary(args.vary):
        for value in values:
            varied = replace(config, response_overrides={name: value})
            sub_out = args.out / "vary" / f"{name}={value:g}"
            sub_records, sub_info = one_sweep(varied, sub_out, args.workers)
            sub = analyse(sub_records, varied, sub_out, sub_info)
            sensitivity.append({"param": name, "value": value, **sub})
    if sensitivity:
        base = {"param": "(fitted model)", "value": "", **result}
        (args.out / "sensitivity.md").write_text(report.sensitivity_md([base, *sensitivity]))
        print(f"wrote {args.out}/sensitivity.md")
        keep = ("param", "value", "overall_success_pct", "findings", "exclusions", "outcomes")
        result["sensitivity"] = [{k: s[k] for k in keep} for s in sensitivity]
    (args.out / "summary.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
    return result


def run_trial_cmd(args: argparse.Namespace) -> dict:
    import numpy as np

    if args.kp <= 0 or args.kp > 10:
        raise ValueError(f"--kp must be in (0, 10], got {args.kp}")
    config = SweepConfig(
        beetles=args.beetle_id + 1,
        trials=1,
        controller=args.controller,
        seed=args.seed,
        backend=args.backend,
        policy=args.policy,
    )
    runner = TrialRunner(config)
    seed = int(np.random.SeedSequence([args.seed, args.beetle_id, 0]).generate_state(1)[0])
    spec = TrialSpec(args.beetle_id, 0, args.kp, args.t_update, args.reverse, seed)
    started = time.perf_counter()
    record = runner.run(spec, None)
    wall = time.perf_counter() - started
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "trial.json").write_text(json.dumps(record) + "\n")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2))
    xy = np.asarray(record["trajectory_xy"])
    ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=1.2, label="beetle (filtered)")
    path = runner.env("continuous").task.paths[int(spec.reverse)]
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
