"""``beetle-sim evaluate``: a trained policy through the replication protocol.

It runs exactly the sweep's protocol (``experiments/protocol.py``: the same beetles,
trial seeds, directions, rests, exclusions and metrics) with the policy as the controller, and
writes the sweep's outputs; the design's Kp labels mean nothing to a policy, so its results are
read by t_update (``beetle-sim compare`` puts it beside other controllers).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from beetle_sim import jsonio
from beetle_sim.controllers.policy import file_sha256, inspect_archive, load_policy
from beetle_sim.experiments.comparison import summarize
from beetle_sim.experiments.options import (
    add_backend,
    add_design,
    add_no_figures,
    add_profile,
    add_seed,
    add_workers,
    executor,
    output_folder,
)
from beetle_sim.experiments.protocol import T_UPDATES, SweepConfig
from beetle_sim.experiments.report import figures_text, success_text, write_sweep_outputs
from beetle_sim.experiments.sweep import one_sweep


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "evaluate",
        parents=[common],
        help="run the replication protocol with a trained policy (load only trusted policy files)",
        description="Run the sweep's protocol with a stable-baselines3 policy as the controller. Loading a "
        "policy file runs pickled code from it: load only files you trust.",
    )
    p.add_argument("--policy", type=Path, required=True, help="a stable-baselines3 .zip (trusted files only)")
    add_backend(p)
    add_profile(p)
    add_design(p)
    add_workers(p)
    add_seed(p)
    add_no_figures(p)
    p.add_argument("--out", type=output_folder, required=True)
    p.set_defaults(run=run_evaluate)


def run_evaluate(args: argparse.Namespace) -> dict:
    inspect_archive(args.policy)
    _, action_type, meta = load_policy(args.policy)  # fail here, clearly, not in a worker
    config = SweepConfig(
        beetles=args.beetles,
        trials=args.trials,
        controller="policy",
        seed=args.seed,
        backend=args.backend,
        policy=str(args.policy),
        policy_sha256=file_sha256(args.policy),
        profile=args.profile,
        decision_clock=args.decision_clock,
    )
    with executor(args) as ex:
        records, info = one_sweep(config, args.out, ex)
    result = write_sweep_outputs(records, config, args.out, info, args.figures)
    groups = summarize(records, uses_kp=False)
    print(
        f"{meta['algo']} policy ({action_type}) on the {args.backend} backend, {info['trials']} trials in "
        f"{info['wall_s']:.0f} s: success {success_text(groups['all'])} over analysed trials; by t_update "
        + ", ".join(f"{t} s {success_text(groups[str(t)])}" for t in T_UPDATES)
    )
    print(f"wrote {args.out}/table_s2.csv, comparison.md, report.md and {figures_text(result)}")
    public = {key: {k: v for k, v in g.items() if not k.startswith("_")} for key, g in groups.items()}
    result.update({**info, "config": config.to_dict(), "by_t_update": public, "algo": meta["algo"]})
    (args.out / "summary.json").write_text(jsonio.dumps(result, indent=1) + "\n")
    return result
