"""Figures of a sweep in the paper's manner (Fig. 2D, 3A-F, S4, S5), as PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beetle_sim.envs.path import Path as TaskPath
from beetle_sim.experiments.analysis import analysed, load_paper_table_s2, pair_records
from beetle_sim.experiments.plotting import draw_sheet, pyplot, save
from beetle_sim.experiments.protocol import KPS, T_UPDATES
from beetle_sim.experiments.responses import S5C_GROUP, elytra_attenuation, s5c_shown

KP_COLORS = {0.25: "tab:red", 0.5: "tab:green", 0.75: "tab:blue"}
FILES = {
    "fig2d": "fig2d_trajectories.png",
    "fig3a": "fig3a_pairs.png",
    "fig3b_e": "fig3b_e_bars.png",
    "fig3f": "fig3f_frequencies.png",
    "figs4": "figs4_turning_distance_speed.png",
    "figs5": "figs5_attenuation.png",
}
"""The file each figure function writes into a sweep folder, in ``all_figures``'s order."""


def draw_path(ax, path: TaskPath) -> None:
    """The sheet, the path and equal axes over the whole floor."""
    draw_sheet(ax)
    ax.plot(path.points[:, 0], path.points[:, 1], color="k", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlim(-610, 610)
    ax.set_ylim(-310, 310)


def _xy(record: dict) -> np.ndarray:
    """A trial's filtered trajectory (floor coordinates, whichever way it ran), 10 Hz."""
    return np.asarray(record["trajectory_xy"]).reshape(-1, 2)


def fig2d(records: list[dict], out: Path) -> Path:
    plt = pyplot()
    path = TaskPath.sine()
    wins = [r for r in analysed(records) if r["success"]]
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
    for r in wins:
        xy = _xy(r)
        axes[0].plot(xy[:, 0], xy[:, 1], color="0.6", lw=0.5)
    draw_path(axes[0], path)
    axes[0].set_title(f"Fig. 2D (simulated): {len(wins)} successful trajectories", fontsize=10)
    points = np.concatenate([_xy(r) for r in wins]) if wins else np.zeros((0, 2))
    axes[1].hist2d(points[:, 0], points[:, 1], bins=[120, 60], range=[[-600, 600], [-300, 300]], cmap="magma_r")
    draw_path(axes[1], path)
    axes[1].set_title("position heatmap of successful navigations", fontsize=10)
    for ax in axes:
        ax.set_xlabel("x (mm)")
    axes[0].set_ylabel("y (mm)")
    return save(fig, out / FILES["fig2d"], dpi=110)


def fig3a(records: list[dict], out: Path) -> Path:
    plt = pyplot()
    path = TaskPath.sine()
    fig, axes = plt.subplots(3, 3, figsize=(13, 7), sharex=True, sharey=True)
    kept = analysed(records)
    for i, t_update in enumerate(T_UPDATES):
        for j, kp in enumerate(KPS):
            ax = axes[i, j]
            trials = pair_records(kept, kp, t_update)
            for r in trials:
                xy = _xy(r)
                ax.plot(xy[:, 0], xy[:, 1], color=KP_COLORS[kp] if r["success"] else "0.75", lw=0.6)
            draw_path(ax, path)
            wins = sum(r["success"] for r in trials)
            ax.set_title(f"Kp {kp}, t_update {t_update} s: {wins}/{len(trials)} reached", fontsize=9)
    fig.suptitle("Fig. 3A (simulated): trajectories per pair (grey: failed)", fontsize=11)
    return save(fig, out / FILES["fig3a"], dpi=100)


def fig3b_e(rows: list[dict], stats: dict, out: Path) -> Path:
    plt = pyplot()
    paper = {(r["kp"], r["t_update_s"]): r for r in load_paper_table_s2()}
    panels = (
        ("success_rate_pct", None, "success rate (%)", None),
        ("tracking_error_mm", "tracking_error_sd_mm", "tracking error (mm)", "tracking_error_mm"),
        ("navigation_time_s", "navigation_time_sd_s", "navigation time (s)", "navigation_time_s"),
        ("control_effort_stimuli", "control_effort_sd_stimuli", "control effort (stimuli)", "control_effort"),
    )
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8))
    width = 0.25
    for ax, (col, sd_col, label, anova_key), letter in zip(axes, panels, "BCDE", strict=True):
        for j, kp in enumerate(KPS):
            x = np.arange(len(T_UPDATES)) + (j - 1) * width
            sim = [next(r for r in rows if r["kp"] == kp and r["t_update_s"] == t)[col] for t in T_UPDATES]
            sd = (
                [next(r for r in rows if r["kp"] == kp and r["t_update_s"] == t)[sd_col] for t in T_UPDATES]
                if sd_col
                else None
            )
            ax.bar(x, sim, width, yerr=sd, color=KP_COLORS[kp], alpha=0.8, capsize=2, label=f"Kp {kp}")
            ax.plot(
                x,
                [paper[(kp, t)][col] for t in T_UPDATES],
                "k_",
                ms=12,
                mew=2,
                label="paper" if j == 0 else None,
            )
        if anova_key:
            for i, t in enumerate(T_UPDATES):
                test = stats["anova"].get(f"{anova_key} @ t_update {t}")
                if test and test["p"] < 0.05:
                    ax.annotate("**", (i, ax.get_ylim()[1] * 0.93), ha="center", fontsize=12)
        ax.set_xticks(range(len(T_UPDATES)), [f"{t} s" for t in T_UPDATES])
        ax.set_xlabel("t_update")
        ax.set_title(f"Fig. 3{letter}: {label}", fontsize=10)
    axes[0].legend(fontsize=7)
    fig.text(
        0.5,
        0.01,
        "bars: simulated mean ± SD; black ticks: paper (Table S2); ** ANOVA across Kp, P < 0.05",
        ha="center",
        fontsize=8,
    )
    return save(fig, out / FILES["fig3b_e"], dpi=110, rect=(0, 0.04, 1, 1))


def fig3f(records: list[dict], out: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    bins = np.arange(9.5, 41.5, 1.0)
    for kp in KPS:
        f = [v for r in analysed(records) if r["kp"] == kp for v in r["frequencies_hz"]]
        if not f:  # a density of nothing is undefined
            continue
        ax.hist(
            f,
            bins=bins,
            histtype="step",
            lw=1.8,
            color=KP_COLORS[kp],
            density=True,
            label=f"Kp {kp} (n={len(f)})",
        )
    ax.set_xlabel("stimulation frequency (Hz)")
    ax.set_ylabel("fraction of steering stimuli")
    ax.set_title("Fig. 3F (simulated): steering frequencies per Kp", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    return save(fig, out / FILES["fig3f"], dpi=110)


def figs4(records: list[dict], out: Path) -> Path:
    plt = pyplot()
    wins = [r for r in analysed(records) if r["success"]]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    for kp in KPS:
        mine = [r for r in wins if r["kp"] == kp]
        angles = [a for r in mine for a in r["turning_angles_deg"]]
        if not angles:
            continue
        axes[0].hist(
            angles,
            bins=np.arange(-90, 91, 5),
            histtype="step",
            lw=1.5,
            color=KP_COLORS[kp],
            density=True,
            label=f"Kp {kp}",
        )
    axes[0].set_xlabel("induced turning angle (deg), left +")
    axes[0].set_title("S4A: turning angles", fontsize=10)
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=7)
    width = 0.25
    for ax, key, label in (
        (axes[1], "distance_to_path_mm", "distance to path (mm)"),
        (axes[2], "linear_speed_mm_s", "linear speed (mm/s)"),
    ):
        for j, kp in enumerate(KPS):
            means, sds = [], []
            for t in T_UPDATES:
                v = [x for r in wins if r["kp"] == kp and r["t_update"] == t for x in r[key]]
                means.append(np.mean(v) if v else np.nan)
                sds.append(np.std(v, ddof=1) if len(v) > 1 else np.nan)
            ax.bar(
                np.arange(3) + (j - 1) * width,
                means,
                width,
                yerr=sds,
                color=KP_COLORS[kp],
                alpha=0.8,
                capsize=2,
            )
        ax.set_xticks(range(3), [f"{t} s" for t in T_UPDATES])
        ax.set_xlabel("t_update")
        ax.set_title(f"S4{'B' if 'distance' in key else 'C'}: {label}, every 500 ms", fontsize=10)
    return save(fig, out / FILES["figs4"], dpi=110)


def figs5(records: list[dict], out: Path) -> Path:
    plt = pyplot()
    kept = analysed(records)
    trials = sorted({r["trial"] for r in records})
    success = [
        np.mean([r["success"] for r in kept if r["trial"] == k]) * 100 if any(r["trial"] == k for r in kept) else np.nan
        for k in trials
    ]
    turning = [
        np.mean([abs(a) for r in records if r["trial"] == k for a in r["turning_angles_deg"]] or [np.nan])
        for k in trials
    ]
    speed = [
        np.mean([v for r in records if r["trial"] == k for v in r["linear_speed_mm_s"]] or [np.nan]) for k in trials
    ]
    fig, axes = plt.subplots(1, 4, figsize=(18, 3.5))
    for ax, values, label in (
        (axes[0], success, "success rate (%)"),
        (axes[1], turning, "mean |turning angle| (deg)"),
        (axes[2], speed, "mean linear speed (mm/s)"),
    ):
        ax.plot(np.array(trials) + 1, values, "o-", color="tab:purple")
        ax.set_xlabel("trial index within a beetle's session")
        ax.set_ylabel(label)
    groups = s5c_shown(elytra_attenuation(records))
    axes[3].errorbar(
        [g["last"] for g in groups], [g["mean_mm_s"] for g in groups], yerr=[g["sd_mm_s"] for g in groups],
        fmt="o-", color="tab:blue", capsize=3,
    )  # fmt: skip
    axes[3].set_xlabel(f"elytra stimuli of a session, groups of {S5C_GROUP} (analysed)")
    axes[3].set_ylabel("elytra speed gain (mm/s)")
    axes[3].set_title("S5C", fontsize=10)
    fig.suptitle("Fig. S5 (simulated): success and responses across a session", fontsize=11)
    return save(fig, out / FILES["figs5"], dpi=110)


def all_figures(records: list[dict], rows: list[dict], stats: dict, out: Path) -> list[Path]:
    return [
        fig2d(records, out),
        fig3a(records, out),
        fig3b_e(rows, stats, out),
        fig3f(records, out),
        figs4(records, out),
        figs5(records, out),
    ]
