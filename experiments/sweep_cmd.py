"""``beetle-sim sweep``: the replication experiment, Table S2 and figures (``--set``: response
parameters changed together for the whole run; ``--vary``: sensitivity, one change per rerun;
``--posterior-draws N``: the experiment again at each of the first N draws of the profile's
posterior, and their records pooled: the posterior predictive beside the point estimate)."""

from __future__ import annotations

import argparse
from dataclasses import replace

from beetle_sim import jsonio, profiles
from beetle_sim.experiments import report
from beetle_sim.experiments.options import (
    add_backend,
    add_controller_settings,
    add_design,
    add_no_figures,
    add_profile,
    add_seed,
    add_set,
    add_workers,
    bounded_int,
    executor,
    output_folder,
    parse_set,
    parse_vary,
)
from beetle_sim.experiments.protocol import SweepConfig
from beetle_sim.experiments.report import write_sweep_outputs
from beetle_sim.experiments.sweep import one_sweep
from beetle_sim.profiles import model_params


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("sweep", parents=[common], help="the paper's Kp x t_update experiment, Table S2 and figures")
    add_design(p)
    p.add_argument("--controller", default="pcontroller", help="pcontroller, fixed, none or random")
    p.add_argument("--fixed-hz", type=float, default=25.0, help="frequency of the fixed-stimulus baseline")
    add_controller_settings(p)
    add_workers(p)
    add_seed(p, help="the trials' randomness (design order, noise, starts)")
    add_seed(p, "--population-seed", help="which beetles: their individual traits (default population 0)")
    add_backend(p)
    add_profile(p)
    add_set(p)
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="PARAM=V1,V2",
        help="sensitivity: rerun the sweep with a response parameter set to each value",
    )
    p.add_argument(
        "--posterior-draws",
        type=bounded_int(0, 100_000),
        default=0,
        metavar="N",
        help="also run the sweep at each of the first N draws of the profile's posterior (calibrated: "
        "assets/profiles/calibrated_posterior.csv; --set values stay on top) and pool them (posterior/)",
    )
    p.add_argument(
        "--variant-figures",
        action="store_true",
        help="draw the figures in every --vary and --posterior-draws folder too (by default only the main "
        "sweep's and the pooled posterior's are drawn; each folder always has its table and report)",
    )
    add_no_figures(p)
    p.add_argument("--out", type=output_folder, required=True)
    p.set_defaults(run=run_sweep_cmd)


def run_sweep_cmd(args: argparse.Namespace) -> dict:
    # Every --set and --vary value is checked before any sweep runs or any file is written.
    overrides = parse_set(args.set, args.profile)
    if args.variant_figures and not args.figures:
        raise ValueError("--variant-figures draws figures and --no-figures draws none: give one of them")
    # The reruns after the sweep, each (label, value, its overrides, its folder): one per --vary
    # value (on top of --set), or one per posterior draw (under --set).
    reruns = [
        (name, value, {**overrides, name: value}, args.out / "vary" / f"{name}={value:g}")
        for name, values in parse_vary(args.vary)
        for value in values
    ]
    if args.posterior_draws:
        if reruns:
            raise ValueError("--posterior-draws and --vary are run one at a time: give one of them")
        draws = profiles.posterior_draws(args.profile, args.posterior_draws)
        reruns = [
            (f"posterior draw {k}", "", {**draw, **overrides}, args.out / "posterior" / f"draw_{k:03d}")
            for k, draw in enumerate(draws)
        ]
    for label, value, changed, _ in reruns:
        try:
            model_params(args.profile, changed)
        except (TypeError, ValueError) as err:
            what = f"--vary {label}={value:g}" if value != "" else f"{label} of {profiles.posterior_path(args.profile)}"
            raise ValueError(f"{what}: {err}") from None
    config = SweepConfig(
        beetles=args.beetles,
        trials=args.trials,
        controller=args.controller,
        seed=args.seed,
        population_seed=args.population_seed,
        fixed_hz=args.fixed_hz,
        lookahead_mm=args.lookahead_mm,
        steer_threshold_deg=args.steer_threshold_deg,
        backend=args.backend,
        profile=args.profile,
        decision_clock=args.decision_clock,
        response_overrides=overrides,
    )
    with executor(args) as ex:
        return _run(args, config, reruns, ex)


def _rerun(config: SweepConfig, reruns: list, ex, figures: bool) -> list[tuple[dict, list[dict], dict]]:
    """Each rerun's sweep, resumable in its own folder, and its outputs written there (the figures
    if ``figures``): (its row of the table, its records, its sweep info) in order. Ray stops after
    the last."""
    done = []
    for i, (label, value, changed, folder) in enumerate(reruns):
        varied = replace(config, response_overrides=changed)
        records, info = one_sweep(varied, folder, ex)
        if i == len(reruns) - 1:
            ex.release()
        done.append(
            (
                {"param": label, "value": value, **write_sweep_outputs(records, varied, folder, info, figures)},
                records,
                info,
            )
        )
    return done


def _run(args: argparse.Namespace, config: SweepConfig, reruns: list, ex) -> dict:
    records, info = one_sweep(config, args.out, ex)
    if not reruns:
        ex.release()  # the simulation is over: Ray stops while the outputs are written
    result = write_sweep_outputs(records, config, args.out, info, args.figures)
    print(
        f"{info['trials']} trials: this run took {info['wall_s']:.0f} s for {info['trials_run']} of them on "
        f"{info['workers']} workers ({info['simulated_per_wall_s']:.0f} simulated s per wall s); "
        f"overall success {result['overall_success_pct']:.1f} % "
        f"({result['exclusions']['successes']}/{result['exclusions']['analysed']} analysed)"
    )
    print(report.table_s2_text(result["table_s2"]))
    for c in result["findings"]:
        print(f"  [{'x' if c['holds'] else ' '}] {c['finding']}: {c['simulated']}")
    print(f"wrote {args.out}/table_s2.csv, comparison.md, report.md and {report.figures_text(result)}")
    result.update({**info, "config": config.to_dict()})

    done = _rerun(config, reruns, ex, args.variant_figures)
    if done and not args.posterior_draws:
        sensitivity = [row for row, _, _ in done]
        label = f"(profile {config.profile}{', with --set' if config.response_overrides else ''})"
        base = {"param": label, "value": "", **result}
        (args.out / "sensitivity.md").write_text(report.sensitivity_md([base, *sensitivity]))
        print(f"wrote {args.out}/sensitivity.md")
        keep = ("param", "value", "overall_success_pct", "findings", "exclusions", "outcomes")
        result["sensitivity"] = [{k: s[k] for k in keep} for s in sensitivity]
    if done and args.posterior_draws:
        result["posterior"] = _pool_posterior(args, config, done, result, ex.workers)
    (args.out / "summary.json").write_text(jsonio.dumps(result, indent=1) + "\n")
    return result


def _pool_posterior(args: argparse.Namespace, config: SweepConfig, done: list, point: dict, workers: int) -> dict:
    """The sweeps at the posterior draws (``posterior/draw_K``, the point estimate's seeds and
    beetles, so the draws differ by their parameters alone) pooled into one experiment of N x
    the beetles (``posterior/pooled``: Table S2, report and figures of the posterior predictive),
    and ``posterior.md``: a row per draw, the pooled one, the point estimate's and the paper's."""
    folder, source = args.out / "posterior", profiles.posterior_path(config.profile)
    runs = [row for row, _, _ in done]
    n = len(done)
    # Draw k's beetles are beetles k * B ... (k + 1) * B - 1 of the pooled experiment.
    pooled = [
        {**r, "beetle": r["beetle"] + k * config.beetles} for k, (_, records, _) in enumerate(done) for r in records
    ]
    simulated = sum(r["navigation_time_s"] for r in pooled)
    wall = sum(draw["wall_s"] for _, _, draw in done)
    info = {
        "trials": len(pooled),
        "trials_run": sum(draw["trials_run"] for _, _, draw in done),
        "wall_s": wall,
        "workers": workers,
        "simulated_s": simulated,
        "simulated_per_wall_s": simulated / max(wall, 1e-9),
        "pooled": f"The records of {n} sweeps pooled, one per posterior draw (draws 0-{n - 1} of "
        f"{source.name}, each on top of the profile and these overrides; "
        f"`posterior/draw_K/`): beetles K x {config.beetles} onwards are draw K's.",
    }
    (folder / "pooled").mkdir(exist_ok=True)
    pooled_config = replace(config, beetles=n * config.beetles)
    summary = write_sweep_outputs(pooled, pooled_config, folder / "pooled", info, args.figures)
    base = {"param": f"(profile {config.profile}: the point estimate)", "value": "", **point}
    rows = [base, *runs, {"param": f"(posterior: {n} draws pooled)", "value": "", **summary}]
    (args.out / "posterior.md").write_text(
        report.sensitivity_md(
            rows,
            title=f"The sweep over {n} draws of the `{config.profile}` posterior",
            intro=f"Draws 0-{n - 1} of `{source.parent.name}/{source.name}` (independent posterior draws), "
            "each run with the point estimate's seeds and beetles; the pooled row is their records together "
            "(`posterior/pooled/`: Table S2, report, figures).",
        )
    )
    print(
        f"posterior: {n} draws, pooled success {summary['overall_success_pct']:.1f} % "
        f"({summary['exclusions']['successes']}/{summary['exclusions']['analysed']} analysed); "
        f"wrote {args.out}/posterior.md and posterior/pooled/"
    )
    keep = ("overall_success_pct", "findings", "exclusions", "outcomes", "table_s2")
    return {
        "draws": n,
        "file": str(source),
        "pooled": {k: summary[k] for k in keep},
        "per_draw": [{k: run[k] for k in ("overall_success_pct", "exclusions")} for run in runs],
    }
