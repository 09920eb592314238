"""``beetle-sim sweep``: the replication experiment, Table S2 and figures (``--set``: response
parameters changed together for the whole run; ``--vary``: sensitivity, one change per rerun;
``--posterior-draws N``: the experiment again at each of the first N draws of the profile's
posterior, and their records pooled: the posterior predictive beside the point estimate)."""

from __future__ import annotations

import argparse
from dataclasses import replace

from beetle_sim import jsonio
from beetle_sim.experiments import report
from beetle_sim.experiments.options import (
    add_backend,
    add_design,
    add_profile,
    add_seed,
    add_workers,
    bounded_int,
    executor,
    output_folder,
    parse_vary,
)
from beetle_sim.experiments.protocol import SweepConfig
from beetle_sim.experiments.report import write_sweep_outputs
from beetle_sim.experiments.sweep import one_sweep
from beetle_sim.profiles import model_params, posterior_draws, posterior_path


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser("sweep", parents=[common], help="the paper's Kp x t_update experiment, Table S2 and figures")
    add_design(p)
    p.add_argument("--controller", default="pcontroller", help="pcontroller, fixed, none or random")
    p.add_argument("--fixed-hz", type=float, default=25.0, help="frequency of the fixed-stimulus baseline")
    add_workers(p)
    add_seed(p, help="the trials' randomness (design order, noise, starts)")
    add_seed(p, "--population-seed", help="which beetles: their individual traits (default population 0)")
    add_backend(p)
    add_profile(p)
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="PARAM=V",
        help="change a model parameter (a ResponseParams field, or a MocapParams one for the capture) from the "
        "profile's value for this sweep (repeat to change several together; the report marks them varied)",
    )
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
    p.add_argument("--out", type=output_folder, required=True)
    p.set_defaults(run=run_sweep_cmd)


def parse_set(items: list[str]) -> dict[str, float]:
    """``--set PARAM=V`` items as overrides (one value each; a parameter set once)."""
    out = {}
    for name, values in parse_vary(items, "--set"):
        if len(values) != 1 or name in out:
            raise ValueError(f"--set takes one value per parameter, once each: got {name}={values} (use --vary)")
        out[name] = values[0]
    return out


def run_sweep_cmd(args: argparse.Namespace) -> dict:
    # Every --set and --vary value is checked before any sweep runs or any file is written.
    overrides = parse_set(args.set)
    try:
        model_params(args.profile, overrides)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{' '.join(f'--set {item}' for item in args.set)}: {err}") from None
    variants = [(name, value) for name, values in parse_vary(args.vary) for value in values]
    for name, value in variants:
        try:
            model_params(args.profile, {**overrides, name: value})
        except (TypeError, ValueError) as err:
            raise ValueError(f"--vary {name}={value:g}: {err}") from None
    draws = posterior_draws(args.profile, args.posterior_draws) if args.posterior_draws else []
    if draws and variants:
        raise ValueError("--posterior-draws and --vary are run one at a time: give one of them")
    config = SweepConfig(
        beetles=args.beetles,
        trials=args.trials,
        controller=args.controller,
        seed=args.seed,
        population_seed=args.population_seed,
        fixed_hz=args.fixed_hz,
        backend=args.backend,
        profile=args.profile,
        decision_clock=args.decision_clock,
        response_overrides=overrides,
    )
    with executor(args) as ex:
        return _run(args, config, variants, draws, ex)


def _run(args: argparse.Namespace, config: SweepConfig, variants: list, draws: list, ex) -> dict:
    records, info = one_sweep(config, args.out, ex)
    if not variants and not draws:
        ex.release()  # the simulation is over: Ray stops while the outputs are written
    result = write_sweep_outputs(records, config, args.out, info)
    print(
        f"{info['trials']} trials: this run took {info['wall_s']:.0f} s for {info['trials_run']} of them on "
        f"{info['workers']} workers ({info['simulated_per_wall_s']:.0f} simulated s per wall s); "
        f"overall success {result['overall_success_pct']:.1f} % "
        f"({result['exclusions']['successes']}/{result['exclusions']['analysed']} analysed)"
    )
    print(report.table_s2_text(result["table_s2"]))
    for c in result["findings"]:
        print(f"  [{'x' if c['holds'] else ' '}] {c['finding']}: {c['simulated']}")
    print(f"wrote {args.out}/table_s2.csv, comparison.md, report.md and {len(result['figures'])} figures")
    result.update({**info, "config": config.to_dict()})

    sensitivity = []
    for i, (name, value) in enumerate(variants):
        varied = replace(config, response_overrides={**config.response_overrides, name: value})
        sub_out = args.out / "vary" / f"{name}={value:g}"
        sub_records, sub_info = one_sweep(varied, sub_out, ex)
        if i == len(variants) - 1:
            ex.release()
        sub = write_sweep_outputs(sub_records, varied, sub_out, sub_info)
        sensitivity.append({"param": name, "value": value, **sub})
    if sensitivity:
        label = f"(profile {config.profile}{', with --set' if config.response_overrides else ''})"
        base = {"param": label, "value": "", **result}
        (args.out / "sensitivity.md").write_text(report.sensitivity_md([base, *sensitivity]))
        print(f"wrote {args.out}/sensitivity.md")
        keep = ("param", "value", "overall_success_pct", "findings", "exclusions", "outcomes")
        result["sensitivity"] = [{k: s[k] for k in keep} for s in sensitivity]
    if draws:
        result["posterior"] = _posterior_sweeps(args, config, draws, result, ex)
    (args.out / "summary.json").write_text(jsonio.dumps(result, indent=1) + "\n")
    return result


def _posterior_sweeps(args: argparse.Namespace, config: SweepConfig, draws: list[dict], point: dict, ex) -> dict:
    """The sweep at each posterior draw (``posterior/draw_K``, the same seeds and beetles as the
    point estimate's, so the draws differ by their parameters alone), then every draw's records
    pooled into one experiment of N x the beetles (``posterior/pooled``: Table S2, report and
    figures of the posterior predictive), and ``posterior.md``: a row per draw, the pooled one,
    the point estimate's and the paper's."""
    folder, source = args.out / "posterior", posterior_path(config.profile)
    pooled, runs, wall, ran = [], [], 0.0, 0
    for k, draw in enumerate(draws):
        at_draw = replace(config, response_overrides={**draw, **config.response_overrides})
        records, info = one_sweep(at_draw, folder / f"draw_{k:03d}", ex)
        if k == len(draws) - 1:
            ex.release()
        runs.append(
            {
                "param": f"posterior draw {k}",
                "value": "",
                **write_sweep_outputs(records, at_draw, folder / f"draw_{k:03d}", info),
            }
        )
        wall, ran = wall + info["wall_s"], ran + info["trials_run"]
        # Draw k's beetles are beetles k * B ... (k + 1) * B - 1 of the pooled experiment.
        pooled += [{**r, "beetle": r["beetle"] + k * config.beetles} for r in records]
    simulated = sum(r["navigation_time_s"] for r in pooled)
    info = {
        "trials": len(pooled),
        "trials_run": ran,
        "wall_s": wall,
        "workers": ex.workers,
        "simulated_s": simulated,
        "simulated_per_wall_s": simulated / max(wall, 1e-9),
        "pooled": f"The records of {len(draws)} sweeps pooled, one per posterior draw (draws 0-{len(draws) - 1} of "
        f"{source.name}, each on top of the profile and these overrides; "
        f"`posterior/draw_K/`): beetles K x {config.beetles} onwards are draw K's.",
    }
    (folder / "pooled").mkdir(exist_ok=True)
    summary = write_sweep_outputs(pooled, replace(config, beetles=len(draws) * config.beetles), folder / "pooled", info)
    base = {"param": f"(profile {config.profile}: the point estimate)", "value": "", **point}
    rows = [base, *runs, {"param": f"(posterior: {len(draws)} draws pooled)", "value": "", **summary}]
    (args.out / "posterior.md").write_text(
        report.sensitivity_md(
            rows,
            title=f"The sweep over {len(draws)} draws of the `{config.profile}` posterior",
            intro=f"Draws 0-{len(draws) - 1} of `{source.parent.name}/{source.name}` (independent posterior draws), "
            "each run with the point estimate's seeds and beetles; the pooled row is their records together "
            "(`posterior/pooled/`: Table S2, report, figures).",
        )
    )
    print(
        f"posterior: {len(draws)} draws, pooled success {summary['overall_success_pct']:.1f} % "
        f"({summary['exclusions']['successes']}/{summary['exclusions']['analysed']} analysed); "
        f"wrote {args.out}/posterior.md and posterior/pooled/"
    )
    keep = ("overall_success_pct", "findings", "exclusions", "outcomes", "table_s2")
    return {
        "draws": len(draws),
        "file": str(source),
        "pooled": {k: summary[k] for k in keep},
        "per_draw": [{k: run[k] for k in ("overall_success_pct", "exclusions")} for run in runs],
    }
