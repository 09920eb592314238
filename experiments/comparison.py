"""Controllers side by side, from finished sweep or evaluation folders: success rate over
analysed trials, and tracking error, navigation time and control effort over successful trials
(as Table S2), per t_update and over all, each tested against the first (Fisher's exact test on
success counts, Welch's t-test on the rest)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy import stats

from beetle_sim.experiments.protocol import T_UPDATES
from beetle_sim.experiments.sweep import load_finished

MEASURES = (
    ("tracking_error_mm", "tracking error (mm)"),
    ("navigation_time_s", "navigation time (s)"),
    ("control_effort", "control effort (stimuli)"),
)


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
    sweep, _, records = load_finished(folder)
    config = sweep.to_dict()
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
