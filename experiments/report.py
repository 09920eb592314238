"""Report formatting, in one place: a sweep's ``comparison.md``, ``report.md``, sensitivity table
and the files ``write_sweep_outputs`` writes; the ``compare`` table of controllers."""

from __future__ import annotations

import math
from dataclasses import fields, replace
from pathlib import Path

from beetle_sim.controllers.pcontroller import STEER_THRESHOLD_DEG
from beetle_sim.envs.task import LOOKAHEAD_MM
from beetle_sim.experiments import analysis, figures, responses
from beetle_sim.experiments.analysis import TABLE_S2_COLUMNS, load_paper_table_s2
from beetle_sim.experiments.comparison import MEASURES
from beetle_sim.experiments.protocol import T_UPDATES, SweepConfig
from beetle_sim.profiles import DEFAULT_PROFILE, load_profile, split_overrides
from beetle_sim.response import FITTED_FIELDS, ResponseParams

PAPER_EXCLUSIONS = {"trials": 228, "unilateral": 30, "marker_loss": 41, "analysed": 157, "successes": 112}
PAPER_S5A_ANALYSED_PER_THIRD = (51, 53)
"""Fig. S5A: analysed trials per third of the session (trials 1-4, 5-8, 9-12), 51 <= n <= 53;
failures in the last third ~23 points above the first."""


def session_thirds(records: list[dict]) -> list[dict]:
    """Per third of each beetle's session (Fig. S5A): trials, exclusions, success."""
    per = (max((r["trial"] for r in records), default=0) + 1) / 3
    out = []
    for k in range(3):
        trials = [r for r in records if k * per <= r["trial"] < (k + 1) * per]
        kept = [r for r in trials if not r["excluded"]]
        out.append(
            {
                "trials": len(trials),
                "unilateral": sum(r["exclusion"] == "unilateral" for r in trials),
                "analysed": len(kept),
                "success_pct": 100.0 * sum(r["success"] for r in kept) / len(kept) if kept else math.nan,
                "success_all_pct": 100.0 * sum(r["success"] for r in trials) / len(trials) if trials else math.nan,
            }
        )
    return out


def _cell(value: float, digits: int = 2) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def comparison_md(rows: list[dict]) -> str:
    paper = {(r["kp"], r["t_update_s"]): r for r in load_paper_table_s2()}
    lines = [
        "# Simulated Table S2 beside the paper's",
        "",
        "Each cell: simulated / paper (delta = simulated - paper). Success rate over analysed trials;",
        "the other columns over successful trials. The simulation was never fitted to Table S2.",
        "",
    ]
    measures = [c for c in TABLE_S2_COLUMNS if c not in ("t_update_s", "kp")]
    lines.append("| t_update (s) | Kp | n analysed | " + " | ".join(measures) + " |")
    lines.append("|---" * (3 + len(measures)) + "|")
    for r in rows:
        ref = paper[(r["kp"], r["t_update_s"])]
        cells = []
        for m in measures:
            sim, pap = r[m], ref[m]
            delta = sim - pap if not math.isnan(sim) else math.nan
            cells.append(f"{_cell(sim)} / {_cell(pap)} ({'+' if delta >= 0 else ''}{_cell(delta)})")
        lines.append(f"| {r['t_update_s']} | {r['kp']} | {r['analysed']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table_s2_text(rows: list[dict]) -> str:
    """Table S2's headline columns, simulated beside the paper's, for a terminal."""
    paper = {(r["kp"], r["t_update_s"]): r for r in load_paper_table_s2()}
    columns = (("success_rate_pct", "success %", 0), ("tracking_error_mm", "track err mm", 1),
               ("navigation_time_s", "nav time s", 0), ("linear_speed_mm_s", "speed mm/s", 1))  # fmt: skip
    head = f"{'t_update':>8} {'Kp':>5} {'n':>3} " + " ".join(f"{label + ' sim/paper':>24}" for _, label, _ in columns)
    lines = [head]
    for r in rows:
        ref = paper[(r["kp"], r["t_update_s"])]
        cells = []
        for name, _, digits in columns:
            sim = "-" if math.isnan(r[name]) else f"{r[name]:.{digits}f}"
            cells.append(f"{sim + ' / ' + f'{ref[name]:.{digits}f}':>24}")
        lines.append(f"{r['t_update_s']:>8.1f} {r['kp']:>5.2f} {r['analysed']:>3} " + " ".join(cells))
    return "\n".join(lines)


def field_docstring(source: str, name: str) -> str:
    """The docstring written directly under the field ``name`` in a dataclass's source, or ""."""
    start = source.find(f"    {name}:")
    if start < 0:
        return ""
    rest = source[source.index("\n", start) + 1 :].lstrip()
    if not rest.startswith('"""'):
        return ""
    return " ".join(rest[3 : rest.index('"""', 3)].split())


MOCAP_ASSUMPTIONS = ("mislabel_fraction", "mislabel_offset_deg")
"""The capture parameters the assumptions table lists: its failure modes that change the navigations."""


def assumptions_md(overrides: dict | None = None, profile: str = DEFAULT_PROFILE) -> str:
    """Every response parameter that is not fitted, and the capture's failure modes, with the
    value this run used and its docstring's source; a value set by the profile or changed by
    ``--set`` / ``--vary`` is marked."""
    import inspect

    from beetle_sim.envs.mocap import MocapParams

    lines = ["| Parameter | Value | Source or reason |", "|---|---|---|"]
    response, capture = split_overrides(overrides or {})
    chosen = load_profile(profile)
    fitted = {*FITTED_FIELDS, "yaw_rate_knots_hz"}
    tables = (
        (ResponseParams, response, chosen.overrides, [f.name for f in fields(ResponseParams) if f.name not in fitted]),
        (MocapParams, capture, chosen.capture, MOCAP_ASSUMPTIONS),
    )
    for cls, changed, profiled, listed in tables:
        source = inspect.getsource(cls)
        params = replace(cls(), **{**profiled, **changed})
        for name in listed:
            mark = " (varied)" if name in changed else (f" (profile {profile})" if name in profiled else "")
            lines.append(f"| `{name}` | {getattr(params, name)!r}{mark} | {field_docstring(source, name)} |")
    return "\n".join(lines)


def profile_text(config: dict) -> str:
    """Which profile ran and what data it saw, for a report's first lines."""
    return load_profile(config.get("profile", DEFAULT_PROFILE)).describe()


def report_md(
    config: dict,
    rows,
    stats,
    freq,
    checks,
    exclusions,
    figures: list[Path] | None,
    sweep_info: dict,
    outcomes=None,
    measured: dict | None = None,
) -> str:
    from beetle_sim import __version__

    invocation = (
        f"; the last invocation ran {sweep_info['trials_run']} of them in {sweep_info['wall_s']:.0f} s wall on "
        f"{sweep_info['workers']} workers ({sweep_info['simulated_per_wall_s']:.0f} simulated s per wall s), the "
        "beetles batched"
        if all(k in sweep_info for k in ("trials_run", "wall_s", "workers", "simulated_per_wall_s"))
        else ""
    )
    lines = [
        "# Replication sweep: simulated navigation beside the paper",
        "",
        f"beetle-sim {__version__}; configuration: `{config}`.",
        f"{sweep_info['trials']} trials, {sweep_info['simulated_s']:.0f} simulated s" + invocation + ".",
        *([f"**{sweep_info['pooled']}**"] if sweep_info.get("pooled") else []),
        *([f"**{sweep_info['rewritten']}**"] if sweep_info.get("rewritten") else []),
        "",
        *(
            [
                f"The `{config['controller']}` controller does not use Kp: rows with the same t_update split its "
                "trials by the design's Kp labels only (compare controllers by t_update: `beetle-sim compare`).",
                "",
            ]
            if config["controller"] != "pcontroller"
            else []
        ),
        f"**What was fitted, and what is predicted.** The beetle is the {profile_text(config)}. The response",
        "model was fitted to Table S1 (turning angle vs frequency) and the response figures (Fig. 1D rise,",
        "Fig. 1F elytra gain) (`beetle-sim fit`); a profile's other values are literature medians or a",
        "calibration's (`assets/profiles/`). No Table S2 number this profile did not see was tuned: those",
        "below are predictions of the model plus the assumptions listed at the end.",
        "",
        f"**Decision clock: `{config['decision_clock']}`.** "
        + (
            "The next decision comes t_update after the stimulus train ends (the reading of 2.4 that Table S2's "
            "0.71-0.83 stimuli per decision imply; `docs/env.md`)."
            if config["decision_clock"] == "after_train"
            else "A decision every t_update from onset to onset (every decision stimulates)."
        )
        + _controller_changes(config),
        "",
        "## Exclusions (2.5)",
        "",
        "| | simulated | paper |",
        "|---|---|---|",
    ]
    for key, label in (
        ("trials", "trials run"),
        ("unilateral", "excluded: >= 15 consecutive stimuli on one antenna"),
        ("marker_loss", "excluded: markers lost > 20 % of the time"),
        ("analysed", "analysed"),
        ("successes", "successful"),
    ):
        lines.append(f"| {label} | {exclusions[key]} | {PAPER_EXCLUSIONS[key]} |")
    if outcomes:
        lines += [
            "",
            "How the simulated trials ended (the paper reports only the exclusions and the successes):",
            "",
            "| outcome | analysed | excluded: unilateral | excluded: marker loss |",
            "|---|---|---|---|",
        ]
        for outcome, c in outcomes.items():
            lines.append(f"| {outcome} | {c['analysed']} | {c['unilateral']} | {c['marker_loss']} |")
    lines += ["", "## The paper's main findings", "", "| Finding | Simulated | Holds |", "|---|---|---|"]
    for c in checks:
        lines.append(f"| {c['finding']} | {c['simulated']} | {'yes' if c['holds'] else '**no**'} |")
    lines += [
        "",
        "## Table S2, simulated",
        "",
        "See `comparison.md` for each cell beside the paper's, with deltas.",
        "",
    ]
    lines.append(
        "| t_update | Kp | success % | tracking error (mm) | navigation time (s) | control effort | "
        "distance to path (mm) | linear speed (mm/s) | n |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lines.append(
            f"| {r['t_update_s']} | {r['kp']} | {_cell(r['success_rate_pct'], 0)} | "
            f"{_cell(r['tracking_error_mm'])} ± {_cell(r['tracking_error_sd_mm'])} | "
            f"{_cell(r['navigation_time_s'], 0)} ± {_cell(r['navigation_time_sd_s'], 0)} | "
            f"{_cell(r['control_effort_stimuli'], 0)} ± {_cell(r['control_effort_sd_stimuli'], 0)} | "
            f"{_cell(r['distance_to_path_mm'])} ± {_cell(r['distance_to_path_sd_mm'])} | "
            f"{_cell(r['linear_speed_mm_s'])} ± {_cell(r['linear_speed_sd_mm_s'])} | {r['analysed']} |"
        )
    if measured is not None:
        lines += [
            "",
            "## The responses inside the navigations (Table S1, Fig. 1F, Fig. S5)",
            "",
            responses.summary_md(measured),
        ]
    lines += ["", "## Statistics (scipy.stats)", "", "| Test | Statistic | p |", "|---|---|---|"]
    for name, t in stats["anova"].items():
        lines.append(f"| one-way ANOVA across Kp: {name} | F = {t['F']:.2f} (df {t['df']}) | {t['p']:.3g} |")
    for name, t in stats["success_chi2"].items():
        lines.append(f"| chi-square, success counts across Kp @ {name} | χ² = {t['chi2']:.2f} | {t['p']:.3g} |")
    for name, t in stats["t_tests"].items():
        lines.append(f"| Welch t-test: {name} | t = {t['t']:.2f} (n {t['n'][0]}, {t['n'][1]}) | {t['p']:.3g} |")
    lines += [
        "",
        "## Steering frequencies (Fig. 3F)",
        "",
        "| Kp | n | median (Hz) | mean (Hz) | skewness | at 10 Hz | at 40 Hz |",
        "|---|---|---|---|---|---|---|",
    ]
    for kp, f in freq.items():
        lines.append(
            f"| {kp} | {f['n']} | {_cell(f['median_hz'], 1)} | {_cell(f['mean_hz'], 1)} | "
            f"{_cell(f['skewness'])} | {_cell(100 * f['share_at_10_hz'], 0)} % | "
            f"{_cell(100 * f['share_at_40_hz'], 0)} % |"
        )
    lines += ["", "## Figures", ""]
    if figures is None:
        lines += [
            "Not drawn in this run (`--no-figures`; a variant's, without `--variant-figures`). The same command "
            "again without `--no-figures` (with `--variant-figures` for a variant) draws them and runs no trial "
            "again; so does `beetle-sim report` on a sweep's own folder.",
            "",
        ]
    for fig in figures or ():
        lines += [f"![{fig.stem}]({fig.name})", ""]
    lines += [
        "## Where the simulation and the paper differ",
        "",
        sweep_info.get("discussion", ""),
        "",
        "## Assumed parameters (no data in the paper)",
        "",
        "The body's and the gait's assumptions are in `assets/README.md`; the response model's:",
        "",
        assumptions_md(config.get("response_overrides"), config.get("profile", DEFAULT_PROFILE)),
        "",
    ]
    return "\n".join(lines)


# The controller's settings a sweep can change: (config key, label, unit, default, what the default is).
CONTROLLER_SETTINGS = (
    ("lookahead_mm", "Look-ahead", " mm", LOOKAHEAD_MM, "an assumption"),
    ("steer_threshold_deg", "Steering threshold", "°", STEER_THRESHOLD_DEG, "the paper's, 3.2"),
)


def _controller_changes(config: dict) -> str:
    """One sentence per controller setting the sweep changed from its default (none: empty)."""
    return "".join(
        f" **{label}: {config[key]:g}{unit}** (`--{key.replace('_', '-')}`; default {default:g}{unit}, {what})."
        for key, label, unit, default, what in CONTROLLER_SETTINGS
        if config.get(key, default) != default
    )


def discussion(rows: list[dict], checks: list[dict], records: list[dict], exclusions: dict, ends: dict) -> str:
    """Where the simulation disagrees with the paper, and the likely reason, from the numbers."""
    paper = {(r["kp"], r["t_update_s"]): r for r in load_paper_table_s2()}
    notes = []
    overall = 100.0 * exclusions["successes"] / max(exclusions["analysed"], 1)
    every = 100.0 * sum(r["success"] for r in records) / max(len(records), 1)
    unilateral = [r for r in records if r["exclusion"] == "unilateral"]
    if unilateral and exclusions["unilateral"] > 1.5 * PAPER_EXCLUSIONS["unilateral"] * len(records) / 228:
        failed = sum(not r["success"] for r in unilateral)
        notes.append(
            f"- **Exclusions for unilateral stimulation**: {len(unilateral)} of {len(records)} trials (paper "
            f"{PAPER_EXCLUSIONS['unilateral']} of {PAPER_EXCLUSIONS['trials']}), {failed} of them failures. "
            "They come from beetles with one weak antenna: the controller keeps "
            "stimulating it, the unilateral block (an assumption: `unilateral_half_count`, `unilateral_reset_s`) "
            "builds, and the trial is excluded. Left and right gains are drawn independently by default (an "
            "assumption: `antenna_side_correlation`, with no data on how a beetle's two antennae co-vary), which "
            "makes lopsided beetles more common than correlated sides would; `--vary "
            "antenna_side_correlation=0.5,0.9` measures how much of the excess that explains."
        )
        notes.append(
            f"- Because those excluded trials are mostly failures, the success rate over analysed trials "
            f"({overall:.1f} %) exceeds the paper's 71 %; over every trial run it is {every:.1f} %."
        )
    failed_analysed = sum(c["analysed"] for o, c in ends.items() if o != "reached")
    paper_failed = PAPER_EXCLUSIONS["analysed"] - PAPER_EXCLUSIONS["successes"]
    expected_failed = paper_failed * exclusions["analysed"] / PAPER_EXCLUSIONS["analysed"]
    if len(records) >= 100 and failed_analysed < 0.5 * expected_failed:
        exits = sum(ends["left_floor"].values())
        mechanism = (
            " A simulated beetle that fails is mostly one the controller cannot turn back: its heading error stays "
            "on one side, so update after update calls for the same antenna, and the run passes 15 before it leaves."
            if ends["left_floor"]["unilateral"] > exits / 2
            else ""
        )
        notes.append(
            f"- **Few failures among analysed trials**: {failed_analysed} of {exclusions['analysed']} (paper "
            f"{paper_failed} of {PAPER_EXCLUSIONS['analysed']}). {exits} trials left the floor and "
            f"{sum(ends['timeout'].values())} reached the 5-minute limit; {ends['left_floor']['unilateral']} of the "
            f"floor exits were excluded as unilateral.{mechanism} The paper's {paper_failed} analysed failures ended "
            "without a run of 15 same-antenna stimuli, so real beetles fail in ways the model lacks, e.g. slower "
            "walking that meets the 5-minute limit or exits with the stimulated side alternating."
        )
    thirds = session_thirds(records)
    low, high = PAPER_S5A_ANALYSED_PER_THIRD

    def joined(key: str, digits: int = 0) -> str:
        return " / ".join(f"{t[key]:.{digits}f}" for t in thirds)

    attenuation_excludes = thirds[-1]["unilateral"] > thirds[0]["unilateral"] + 5 and thirds[-1]["analysed"] < low - 8
    if len(records) >= 100 and attenuation_excludes:
        notes.append(
            "- **Attenuation shows up as exclusions, not failures** (Fig. S5A): analysed trials per third of the "
            f"session {joined('analysed')} (paper {low}-{high} each), unilateral exclusions {joined('unilateral')}; "
            f"success over analysed trials {joined('success_pct')} %, over all trials {joined('success_all_pct')} % "
            "(paper: failures ~23 points more in "
            "the last third than the first, among analysed trials spread evenly). Here an attenuated beetle is "
            "steered into long one-sided runs and excluded, so the session's attenuation, which the paper counted "
            "as failures, mostly leaves the analysed success rate; `sensitivity.md` shows what else moves it (the "
            "heading wander most, which Table S1's SDs bound from above: `beetle-sim profile --param "
            "wander_yaw_sd_deg_s=0,4,12,16`)."
        )
    nav = [
        r["navigation_time_s"] / paper[(r["kp"], r["t_update_s"])]["navigation_time_s"]
        for r in rows
        if not math.isnan(r["navigation_time_s"])
    ]
    if nav and sum(nav) / len(nav) < 0.8:
        notes.append(
            f"- **Navigation is faster** than the paper's (simulated / paper time {sum(nav) / len(nav):.2f} on "
            "average) and control effort correspondingly close or lower: the free walking speed, the elytra run's "
            "fade and the pauses are assumptions with no data, and the paper's beetles dragged 1.5 m of tether "
            "wire, which the model leaves out."
        )
    te = [
        (r["tracking_error_mm"], paper[(r["kp"], r["t_update_s"])]["tracking_error_mm"])
        for r in rows
        if not math.isnan(r["tracking_error_mm"])
    ]
    if te and sum(a for a, _ in te) > 1.3 * sum(b for _, b in te):
        notes.append(
            "- **Tracking errors are larger** than the paper's. The controller's look-ahead radius "
            "(`--lookahead-mm`) and the carrot's arrival distance are assumptions (the paper gives neither), and so "
            "are the heading wander and the start pose; but on the "
            "reduced backend a beetle without failures, wander or bouts keeps 10-12 mm at t_update 1.0 for "
            "look-aheads of 25-100 mm, and 5-6 mm when it steers above 10° instead of the paper's 25° "
            "(docs/measured.md, stop 30): the deadband, not the beetle's failures, sets the floor."
        )
    for c in checks:
        if not c["holds"]:
            notes.append(f"- Not reproduced: {c['finding']} (simulated {c['simulated']}).")
    if not notes:
        notes.append("- Every main finding checked above holds; see comparison.md for the cell-level deltas.")
    return "\n".join(notes)


def sensitivity_md(
    runs: list[dict], title: str = "Sensitivity of the key results to assumed parameters", intro: str = ""
) -> str:
    """One row per sweep (``sweep --vary``, ``--posterior-draws``): success, exclusions and analysed
    failures, the paper's last."""
    lines = [
        f"# {title}",
        "",
        *([intro, ""] if intro else []),
        "Success over analysed trials (the paper's measure); the share of all trials run that reached the",
        "destination, excluded ones included (the paper does not report it); the exclusions behind the",
        "difference; then the t_update 1.0 / Kp 0.5 tracking error and the Kp 0.5 success per t_update.",
        "",
        "| Parameter | Value | success % (analysed) | reached % (all trials) | analysed | analysed failures | "
        "excluded: unilateral | excluded: marker loss | t_update 1.0 / Kp 0.5 tracking error (mm) | "
        "success @ 1.0 / 1.5 / 2.0 s (Kp 0.5) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]

    def row(label, value, success, reached, e, by) -> str:
        return (
            f"| {label} | {value} | {success:.1f} | {reached} | {e['analysed']} | {e['analysed'] - e['successes']} | "
            f"{e['unilateral']} | {e['marker_loss']} | {by[(0.5, 1.0)]['tracking_error_mm']:.2f} | "
            + " / ".join(f"{by[(0.5, t)]['success_rate_pct']:.0f}" for t in (1.0, 1.5, 2.0))
            + " |"
        )

    for s in runs:
        e = s["exclusions"]
        reached = f"{100.0 * sum(s['outcomes'].get('reached', {}).values()) / max(e['trials'], 1):.1f}"
        by = {(r["kp"], r["t_update_s"]): r for r in s["table_s2"]}
        lines.append(row(s["param"], s["value"], s["overall_success_pct"], reached, e, by))
    paper = {(r["kp"], r["t_update_s"]): r for r in load_paper_table_s2()}
    success = 100.0 * PAPER_EXCLUSIONS["successes"] / PAPER_EXCLUSIONS["analysed"]
    lines.append(row("(paper, 2.5 and Table S2)", "", success, "not reported", PAPER_EXCLUSIONS, paper))
    return "\n".join(lines) + "\n"


def success_text(group: dict) -> str:
    """A group's success rate over analysed trials, with the counts."""
    return f"{group['success_rate_pct']:.1f} % ({group['successes']}/{group['analysed']})"


def _stars(p) -> str:
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return ""
    return " ***" if p < 0.001 else " **" if p < 0.01 else " *" if p < 0.05 else ""


def _mean_sd_cell(mean: float, sd: float, digits: int = 1) -> str:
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
                _mean_sd_cell(r[name], r[f"{name}_sd"], 2 if name == "tracking_error_mm" else 1)
                + _stars(r.get(f"{name}_p"))
                for name, _ in MEASURES
            ]
            lines.append(
                f"| {key} | {r['controller']} | {success}{_stars(r.get('success_p'))} ({r['successes']}/"
                f"{r['analysed']}) | {r['excluded']} | {r['success_all_trials_pct']:.1f} | " + " | ".join(cells) + " |"
            )
    return "\n".join(lines) + "\n"


def figures_text(result: dict) -> str:
    """What ``write_sweep_outputs`` drew, for a command's last line."""
    return f"{len(result['figures'])} figures" if result["figures"] else "no figures (--no-figures)"


def write_sweep_outputs(
    records: list[dict], config: SweepConfig, out: Path, sweep_info: dict, draw_figures: bool = True
) -> dict:
    """Write table_s2.csv, comparison.md, report.md and (if ``draw_figures``) the figures into
    ``out``; without them, figures an earlier run left there are removed, as they are not of
    these records."""
    rows = analysis.table_s2(records)
    stats = analysis.statistics(records)
    freq = analysis.frequency_summary(records)
    checks = analysis.findings(records, rows, freq)
    exclusions = analysis.exclusion_counts(records)
    outcomes = analysis.outcome_counts(records)
    measured = responses.summary(records)
    analysis.write_table_s2(rows, out / "table_s2.csv")
    (out / "comparison.md").write_text(comparison_md(rows))
    figs = figures.all_figures(records, rows, stats, out) if draw_figures else None
    if not draw_figures:
        for name in figures.FILES.values():
            (out / name).unlink(missing_ok=True)
    sweep_info = {**sweep_info, "discussion": discussion(rows, checks, records, exclusions, outcomes)}
    (out / "report.md").write_text(
        report_md(config.to_dict(), rows, stats, freq, checks, exclusions, figs, sweep_info, outcomes, measured)
    )
    overall = 100.0 * exclusions["successes"] / max(exclusions["analysed"], 1)
    return {
        "table_s2": rows,
        "statistics": stats,
        "frequencies": {str(k): v for k, v in freq.items()},
        "findings": checks,
        "exclusions": exclusions,
        "outcomes": outcomes,
        "responses": measured,
        "overall_success_pct": overall,
        "figures": [str(f) for f in figs or ()],
    }
