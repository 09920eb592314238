"""``beetle-sim evaluate`` (a trained policy through the replication protocol) and ``beetle-sim
compare`` (controllers side by side).

``evaluate`` runs exactly the sweep's protocol (``experiments/protocol.py``: the same beetles,
trial seeds, directions, rests, exclusions and metrics) with the policy as the controller, and
writes the sweep's outputs; the design's Kp labels mean nothing to a policy, so its results are
read by t_update. ``compare`` reads finished sweep or evaluation folders and writes one table:
success rate over analysed trials, and tracking error, navigation time and control effort over
successful trials (as Table S2), per t_update and over all, each controller tested against the
first one (Fisher's exact test on success counts, Welch's t-test on the rest).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from beetle_sim.controllers.policy import file_sha256, inspect_archive, load_policy
from beetle_sim.experiments.protocol import T_UPDATES, SweepConfig
from beetle_sim.experiments.sweep import load_all

MEASURES = (
    ("tracking_error_mm", "tracking error (mm)"),
    ("navigation_time_s", "navigation time (s)"),
    ("control_effort", "control effort (stimuli)"),
)


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "evaluate",
        parents=[common],
        help="run the replication protocol with a trained policy (load only trusted policy files)",
        description="Run the sweep's protocol with a stable-baselines3 policy as the controller. Loading a "
        "policy file runs pickled code from it: load only files you trust.",
    )
    p.add_argument("--policy", type=Path, required=True, help="a stable-baselines3 .zip (trusted files only)")
    p.add_argument("--backend", default="physics", help="physics (default) or reduced")
    p.add_argument("--beetles", type=int, default=SweepConfig.beetles)
    p.add_argument("--trials", type=int, default=SweepConfig.trials, help="trials per beetle")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(run=run_evaluate)

    c = sub.add_parser("compare", parents=[common], help="controllers side by side, from sweep/evaluate folders")
    c.add_argument("dirs", type=Path, nargs="+", help="sweep or evaluate output folders; the first is the reference")
    c.add_argument("--kp", type=float, default=None, help="keep only this Kp's trials of controllers that use Kp")
    c.add_argument("--out", type=Path, default=Path("out/compare"))
    c.set_defaults(run=run_compare)


def run_evaluate(args: argparse.Namespace) -> dict:
    from beetle_sim.experiments.sweep_cmd import analyse, one_sweep

    if not 1 <= args.workers <= 64:
        raise ValueError(f"--workers must be in [1, 64], got {args.workers}")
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
    )
    records, info = one_sweep(config, args.out, args.workers)
    result = analyse(records, config, args.out, info)
    groups = summarize(records, uses_kp=False)
    print(
        f"{meta['algo']} policy ({action_type}) on the {args.backend} backend, {info['trials']} trials in "
        f"{info['wall_s']:.0f} s: success {_pct(groups['all'])} over analysed trials; by t_update "
        + ", ".join(f"{t} s {_pct(groups[str(t)])}" for t in T_UPDATES)
    )
    print(f"wrote {args.out}/table_s2.csv, comparison.md, report.md and {len(result['figures'])} figures")
    public = {key: {k: v for k, v in g.items() if not k.startswith("_")} for key, g in groups.items()}
    result.update({**info, "config": config.to_dict(), "by_t_update": public, "algo": meta["algo"]})
    (args.out / "summary.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
    return result


def _pct(group: dict) -> str:
    return f"{group['success_rate_pct']:.1f} % ({group['successes']}/{group['analysed']})"


def _mean_sd(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if not len(v):
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else math.nan


def summarize(records: list[dict], uses_kp: bool, kp: float | None = None) -> dict:
    """Per t_update (and ``all``): counts, success rate and the Table S2 measures."""
    if uses_kp and kp is not None:
        records = [r for r in records if r["kp"] == kp]
    out = {}
    for key in [*(str(t) for t in T_UPDATES), "all"]:
        trials = [r for r in records if key == "all" or r["t_update"] == float(key)]
        kept = [r for r in trials if not r["excluded"]]
        wins = [r for r in kept if r["success"]]
        group = {
            "trials": len(trials),
            "excluded": len(trials) - len(kept),
            "analysed": len(kept),
            "successes": len(wins),
            "success_rate_pct": 100.0 * len(wins) / len(kept) if kept else math.nan,
            "success_all_trials_pct": 100.0 * sum(r["success"] for r in trials) / len(trials) if trials else math.nan,
        }
        for name, _ in MEASURES:
            group[name], group[f"{name}_sd"] = _mean_sd([r[name] for r in wins])
            group[f"_{name}"] = [r[name] for r in wins]
        out[key] = group
    return out


def load_run(folder: Path) -> tuple[str, dict, list[dict]]:
    """A finished sweep or evaluation folder: its label, configuration and records."""
    meta_path = folder / "sweep.json"
    if not meta_path.is_file():
        raise ValueError(f"{folder} is not a sweep or evaluate output folder (no sweep.json)")
    config = json.loads(meta_path.read_text())["config"]
    records = load_all(SweepConfig(**config), folder)
    expected = config["beetles"] * config["trials"]
    if len(records) < expected:
        raise ValueError(f"{folder} is unfinished ({len(records)} of {expected} trials): rerun its command first")
    label = config["controller"]
    if label == "policy":
        label = f"policy {config['policy']}"
    if config.get("backend", "physics") != "physics":
        label += f" ({config['backend']})"
    return label, config, records


def compare(folders: list[Path], kp: float | None = None) -> list[dict]:
    """One row per controller and t_update group, with tests against the first controller."""
    runs = []
    for folder in folders:
        label, config, records = load_run(folder)
        uses_kp = config["controller"] == "pcontroller"
        if uses_kp and kp is not None:
            label += f" Kp {kp:g}"
        runs.append((label, str(folder), summarize(records, uses_kp, kp)))
    rows = []
    _, _, reference = runs[0]
    for label, folder, groups in runs:
        for key, g in groups.items():
            ref = reference[key]
            row = {"controller": label, "folder": folder, "t_update_s": key}
            row.update({k: v for k, v in g.items() if not k.startswith("_")})
            if g is not ref:
                table = [
                    [g["successes"], g["analysed"] - g["successes"]],
                    [ref["successes"], ref["analysed"] - ref["successes"]],
                ]
                tested = g["analysed"] and ref["analysed"]
                row["success_p"] = float(stats.fisher_exact(table)[1]) if tested else math.nan
                for name, _ in MEASURES:
                    a, b = g[f"_{name}"], ref[f"_{name}"]
                    ok = len(a) >= 2 and len(b) >= 2 and (np.std(a) > 0 or np.std(b) > 0)
                    row[f"{name}_p"] = float(stats.ttest_ind(a, b, equal_var=False)[1]) if ok else math.nan
            rows.append(row)
    return rows


def _stars(p) -> str:
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return ""
    return " ***" if p < 0.001 else " **" if p < 0.01 else " *" if p < 0.05 else ""


def _cell(mean: float, sd: float, digits: int = 1) -> str:
    if math.isnan(mean):
        return "-"
    return f"{mean:.{digits}f} ± {sd:.{digits}f}" if not math.isnan(sd) else f"{mean:.{digits}f}"


def compare_md(rows: list[dict]) -> str:
    reference = rows[0]["controller"]
    lines = [
        "# Controllers compared on the replication protocol",
        "",
        f"Reference (tests are against it): **{reference}**. Success rate over analysed trials (exclusions as "
        "in 2.5), and over every trial run; the measures over successful trials, mean ± SD. Fisher's exact "
        "test on success counts, Welch's t-test on the measures: * p < 0.05, ** p < 0.01, *** p < 0.001 "
        "(p-values in compare.csv).",
        "",
        "| t_update (s) | controller | success % (n) | excluded | success % of all trials | "
        + " | ".join(label for _, label in MEASURES)
        + " |",
        "|---|---|---|---|---|" + "---|" * len(MEASURES),
    ]
    for key in [*(str(t) for t in T_UPDATES), "all"]:
        for r in (r for r in rows if r["t_update_s"] == key):
            success = "-" if math.isnan(r["success_rate_pct"]) else f"{r['success_rate_pct']:.1f}"
            cells = [
                _cell(r[name], r[f"{name}_sd"], 2 if name == "tracking_error_mm" else 1) + _stars(r.get(f"{name}_p"))
                for name, _ in MEASURES
            ]
            lines.append(
                f"| {key} | {r['controller']} | {success}{_stars(r.get('success_p'))} ({r['successes']}/"
                f"{r['analysed']}) | {r['excluded']} | {r['success_all_trials_pct']:.1f} | " + " | ".join(cells) + " |"
            )
    return "\n".join(lines) + "\n"


def run_compare(args: argparse.Namespace) -> dict:
    if len(args.dirs) < 2:
        raise ValueError("compare needs at least two folders")
    rows = compare(args.dirs, args.kp)
    args.out.mkdir(parents=True, exist_ok=True)
    text = compare_md(rows)
    (args.out / "compare.md").write_text(text)
    with (args.out / "compare.csv").open("w", newline="") as f:
        names = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
        writer = csv.DictWriter(f, fieldnames=names)
        writer.writeheader()
        writer.writerows(rows)
    print(text)
    print(f"wrote {args.out}/compare.md and compare.csv")
    return {"rows": rows}
