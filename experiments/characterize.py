"""``beetle-sim characterize``: the paper's turning/thrust characterisation on the physics.

Virtual beetles walk freely and receive antenna stimuli on both sides across 10-40 Hz and
elytra stimuli (``beetle_sim.characterization``); turning angles are measured from the
physics trajectory and grouped into Table S1's bins with the ±2.7 SD outlier rule. Each measure
is reported twice: from the body's true poses (what the fit targets) and through the profile's
motion capture, as the paper measured (its filtered trajectory, 2.5).
"""

from __future__ import annotations

import argparse
import csv
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from beetle_sim import jsonio
from beetle_sim.beetle import make_beetle
from beetle_sim.characterization import (
    FREQUENCY_BINS_HZ,
    TRACE_AFTER_S,
    TRACE_BEFORE_S,
    TRACE_HZ,
    CharacterizationProtocol,
    CharacterizationResult,
    run_characterization,
)
from beetle_sim.envs.mocap import load_capture_params
from beetle_sim.experiments.options import (
    add_backend,
    add_profile,
    add_seed,
    add_workers,
    bounded_int,
    executor,
    output_folder,
)
from beetle_sim.experiments.plotting import pyplot, save
from beetle_sim.reference import load_table_s1
from beetle_sim.response import load_response_params


def register(sub, common: argparse.ArgumentParser) -> None:
    defaults = CharacterizationProtocol()
    p = sub.add_parser("characterize", parents=[common], help="simulate Table S1 and Fig. 1D-F from physics")
    limits = CharacterizationProtocol.LIMITS
    p.add_argument(
        "--beetles", type=bounded_int(*limits["beetles"]), default=defaults.beetles, help="virtual beetles (paper: 16)"
    )
    p.add_argument(
        "--stimuli",
        type=bounded_int(*limits["antenna_stimuli"]),
        default=defaults.antenna_stimuli,
        help="antenna stimuli per beetle",
    )
    p.add_argument(
        "--elytra-stimuli",
        type=bounded_int(*limits["elytra_stimuli"]),
        default=defaults.elytra_stimuli,
        help="elytra stimuli per beetle",
    )
    add_seed(p, help="schedules and free behaviour")
    add_seed(p, "--population", help="population seed: which beetles")
    add_workers(p)
    add_backend(p)
    add_profile(p)
    p.add_argument("--out", type=output_folder, default=Path("out/characterize"), help="output folder")
    p.set_defaults(run=run)


def _plot(result: CharacterizationResult, rows: list[dict], out: Path) -> list[Path]:
    plt = pyplot()
    paper = load_table_s1()
    paths = []
    t = np.arange(-round(TRACE_BEFORE_S * TRACE_HZ), round(TRACE_AFTER_S * TRACE_HZ)) / TRACE_HZ
    sides = np.array(result.side)
    freqs = np.array(result.frequency_hz)
    traces = np.array(result.yaw_traces)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, side in zip(axes, ("right", "left"), strict=True):
        for (low, high), color in zip(FREQUENCY_BINS_HZ, ("#9ecae1", "#4292c6", "#2171b5", "#08306b"), strict=True):
            sel = (sides == side) & (freqs >= low) & (freqs <= high)
            if not sel.any():
                continue
            mean, sd = traces[sel].mean(axis=0), traces[sel].std(axis=0)
            ax.plot(t, mean, color=color, label=f"{low}-{high} Hz (n={sel.sum()})")
            ax.fill_between(t, mean - sd, mean + sd, color=color, alpha=0.12)
        ax.axvspan(0.0, 0.4, color="0.85", zorder=0, label="400 ms train")
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_title(f"{side} antenna stimulated")
        ax.set_xlabel("time from onset (s)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("angular speed (deg/s), CCW +")
    fig.suptitle("Fig. 1D / S2 (simulated): angular speed around antenna stimulation, mean ± SD", fontsize=10)
    paths.append(save(fig, out / "fig1d_angular_speed.png", dpi=120))

    fig, ax = plt.subplots(figsize=(6, 4))
    centres = np.array([(low + high) / 2 for low, high in FREQUENCY_BINS_HZ])
    for side, color in (("right", "tab:red"), ("left", "tab:green")):
        sim = [r for r in rows if r["side"] == side]
        ref = [r for r in paper if r["side"] == side]
        ax.errorbar(
            centres - 0.6,
            [r["mean_deg"] for r in sim],
            [r["sd_deg"] for r in sim],
            fmt="o",
            color=color,
            capsize=3,
            label=f"{side} antenna, simulated",
        )
        ax.errorbar(
            centres + 0.6,
            [r["mean_deg"] for r in ref],
            [r["sd_deg"] for r in ref],
            fmt="s",
            color=color,
            mfc="white",
            capsize=3,
            label=f"{side} antenna, paper (Table S1)",
        )
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xticks(centres, [f"{low}-{high}" for low, high in FREQUENCY_BINS_HZ])
    ax.set_xlabel("stimulation frequency (Hz)")
    ax.set_ylabel("turning angle (deg), left turn +")
    ax.set_title("Fig. 1E: turning angle vs frequency, mean ± SD", fontsize=10)
    ax.legend(fontsize=7)
    paths.append(save(fig, out / "fig1e_turning_angle.png", dpi=120))

    fig, ax = plt.subplots(figsize=(6, 3.8))
    if result.speed_traces:
        speed = np.array(result.speed_traces)
        mean, sd = speed.mean(axis=0), speed.std(axis=0)
        ax.plot(t, mean, color="tab:blue", label=f"elytra stimulation (n={len(speed)})")
        ax.fill_between(t, mean - sd, mean + sd, color="tab:blue", alpha=0.15)
    ax.axvspan(0.0, 0.2, color="0.85", zorder=0, label="200 ms train")
    ax.set_xlabel("time from onset (s)")
    ax.set_ylabel("speed (mm/s)")
    ax.set_title("Fig. 1F (simulated): forward speed around elytra stimulation, mean ± SD", fontsize=10)
    ax.legend(fontsize=7)
    paths.append(save(fig, out / "fig1f_forward_speed.png", dpi=120))
    return paths


def _write_csv(path: Path, header: list[str], rows) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def run(args: argparse.Namespace) -> dict:
    protocol = replace(
        CharacterizationProtocol(),
        beetles=args.beetles,
        antenna_stimuli=args.stimuli,
        elytra_stimuli=args.elytra_stimuli,
        capture=load_capture_params(args.profile),
    )
    started = time.perf_counter()
    beetle = make_beetle(args.backend, args.population, load_response_params(profile=args.profile))
    with executor(args) as ex, tqdm(total=protocol.beetles, desc="characterize", unit="beetle", disable=None) as bar:
        result = run_characterization(
            protocol, beetle, args.population, args.seed, ex, progress=lambda done, total: bar.update(1)
        )
    wall = time.perf_counter() - started
    rows = result.table_s1(protocol.outlier_sd)
    captured = result.table_s1(protocol.outlier_sd, captured=True)
    gains = result.elytra_gain_mm_s
    elytra_gain, captured_gain = (
        float(np.mean(g)) if len(g) else float("nan") for g in (gains, result.captured_elytra_gain_mm_s)
    )

    args.out.mkdir(parents=True, exist_ok=True)
    _write_csv(
        args.out / "stimuli.csv",
        ["beetle", "side", "frequency_hz", "turning_angle_deg", "commanded_angle_deg"],
        zip(
            result.beetle,
            result.side,
            result.frequency_hz,
            result.angle_deg,
            result.commanded_angle_deg,
            strict=True,
        ),
    )
    paper = load_table_s1()
    _write_csv(
        args.out / "table_s1.csv",
        [
            *("side", "freq_low_hz", "freq_high_hz", "mean_deg", "sd_deg", "n", "paper_mean_deg", "paper_sd_deg"),
            *("captured_mean_deg", "captured_sd_deg", "captured_n"),
        ],
        (
            [
                r["side"],
                r["freq_low_hz"],
                r["freq_high_hz"],
                f"{r['mean_deg']:.2f}",
                f"{r['sd_deg']:.2f}",
                r["n"],
                p["mean_deg"],
                p["sd_deg"],
                f"{c['mean_deg']:.2f}",
                f"{c['sd_deg']:.2f}",
                c["n"],
            ]
            for r, p, c in zip(rows, paper, captured, strict=True)
        ),
    )
    plots = _plot(result, rows, args.out)

    print(
        f"characterisation: {protocol.beetles} beetles, {len(result.angle_deg)} antenna and "
        f"{len(gains)} elytra stimuli, {result.simulated_s:.0f} simulated s in {wall:.0f} s"
    )
    print(
        f"{'antenna':<8}{'bin (Hz)':>9}{'sim mean':>10}{'paper':>8}{'delta':>8}"
        f"{'sim SD':>9}{'paper':>8}{'ratio':>7}{'n':>5}{'captured':>10}{'SD':>7}"
    )
    for r, p, c in zip(rows, paper, captured, strict=True):
        print(
            f"{r['side']:<8}{r['freq_low_hz']:>5}-{r['freq_high_hz']:<3}{r['mean_deg']:>10.2f}{p['mean_deg']:>8.2f}"
            f"{r['mean_deg'] - p['mean_deg']:>+8.2f}{r['sd_deg']:>9.2f}{p['sd_deg']:>8.2f}"
            f"{r['sd_deg'] / p['sd_deg']:>7.2f}{r['n']:>5}{c['mean_deg']:>10.2f}{c['sd_deg']:>7.2f}"
        )
    print(
        f"elytra: forward speed +{elytra_gain:.1f} mm/s on average, +{captured_gain:.1f} through the capture "
        "(paper: ~40 mm/s)"
    )
    print("(captured: measured as the paper did, on the motion capture's filtered trajectory)")
    print(f"wrote {args.out}/stimuli.csv, table_s1.csv, summary.json and {len(plots)} figures")
    summary = {
        "table_s1": rows,
        "elytra_speed_gain_mm_s": elytra_gain,
        "table_s1_captured": captured,
        "elytra_speed_gain_captured_mm_s": captured_gain,
        "paper_table_s1": paper,
        "beetles": protocol.beetles,
        "antenna_stimuli": len(result.angle_deg),
        "elytra_stimuli": len(gains),
        "seed": args.seed,
        "population": args.population,
        "simulated_s": result.simulated_s,
        "wall_s": wall,
        "unstable": result.unstable,
        "figures": [str(p) for p in plots],
    }
    (args.out / "summary.json").write_text(jsonio.dumps(summary, indent=1) + "\n")
    return summary
