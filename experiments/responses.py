"""The beetle's responses measured inside the navigations, as the paper measured them.

Table S1 and Fig. 1E came from the Kp 0.5 navigations (2.5: N = 16 beetles, n = 859 stimuli),
Fig. S5 from the session's trials in order, Table S2's control effort from the stimuli each
successful trial received. Each function here reads a sweep's records only, so every sweep (and
the calibration) measures the simulated beetle the same way:

- ``navigation_table_s1``: turning angle (heading change over the turn window of the filtered
  trajectory, ``protocol.TURN_WINDOW_S``) per antenna and frequency bin, ±2.7 SD trimmed, over
  the analysed navigations of one Kp; ``table_s1_match`` scores it against the paper's band.
  Every report gives it over the successful navigations alone beside it: the paper's n = 859
  is what its Table S2 implies for those (``PAPER_TABLE_S1_STIMULI``), not for all analysed ones;
- ``elytra_gain``: Fig. 1F's speed gain per elytra stimulus (``protocol.ELYTRA_WINDOW_S``);
  ``elytra_by_answer``: the same gain split by what the beetle did with each stimulus;
- ``session_attenuation``: Fig. S5A (failures, trials 1-4 against 9-12) and S5B (turning angle
  per bin, the same groups; pooled Welch t-test); ``elytra_attenuation``: Fig. S5C (the elytra
  gain over each beetle's elytra stimuli in order, in groups of twenty);
- ``stimuli_per_decision``: control effort over the decisions a successful trial took, per
  t_update, all stimuli and antenna stimuli apart;
- ``turning_by_run_position``: where Table S1's grading goes in the navigations: the turning
  angle per bin for a run's first stimulus, its second, and its later ones (the controller calls
  for the same antenna again when the beetle has not turned), and in the analysed trials that
  reached the destination against those that failed;
- ``turning_by_answer``: what the beetle did with each of those stimuli (``response.ANSWERS``:
  answered, woke, missed, stopped, frozen, escaping), per bin, and the turning angle over all of
  them (the paper's measure) beside the answered ones alone; ``unilateral_answers``: the same
  answers deep in the one-sided runs that excluded trials.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import stats

from beetle_sim.characterization import FREQUENCY_BINS_HZ, frequency_bin, table_s1_rows, trimmed_stats
from beetle_sim.envs.task import UNILATERAL_LIMIT
from beetle_sim.experiments.protocol import T_UPDATES
from beetle_sim.reference import load_table_s1
from beetle_sim.response import ANSWERED, ANSWERS, BACKED, FEIGNED, STOPPED, WOKE
from beetle_sim.stimuli import turn_sign

OUTLIER_SD = 2.7
"""Table S1's outlier rule (2.5)."""
MEAN_TOLERANCE_DEG, SD_TOLERANCE = 2.5, 0.35
"""A bin matches Table S1 when its mean is within ±2.5° and its SD within ±35 % (issue 3)."""
TABLE_S1_KP = 0.5
"""Table S1 came from the Kp 0.5 navigations (2.5)."""
PAPER_TABLE_S1_STIMULI = 859
"""Fig. 1E's n (N = 16 beetles). Table S2's Kp 0.5 row implies ~1,330 stimuli in the successful
navigations (success rate x 157 / 9 analysed trials x stimuli per successful trial, summed over
t_update). Bridged by each sweep's own share of antenna stimuli and turns per failed trial, that
is 807-887 measured turns for the successful navigations and 1,023-1,371 for all analysed ones,
over the three profiles' default physics sweeps and the calibrated profile's seven replicates
(``tools/table_s1_readings.py``, docs/measured.md stop 38). Which navigations the paper pooled is
not stated (2.5); the count favours the successful ones."""
EARLY, LATE = range(0, 4), range(8, 12)
"""Fig. S5's groups: trials 1-4 and 9-12 of a beetle's twelve."""
PAPER_ELYTRA_GAIN_MM_S = 40.0
"""Fig. 1F: forward speed rises by ~40 mm/s on average (3.1)."""
PAPER_S5A_RISE_POINTS = 23.0
"""Fig. S5A: failures ~23 points more likely in trials 9-12 than 1-4."""
PAPER_STIMULI_PER_DECISION = {1.0: (0.71, 0.74), 1.5: (0.76, 0.80), 2.0: (0.81, 0.83)}
"""Table S2: control effort / (navigation time / t_update), successful trials (literature.md)."""


def _antenna_samples(records: list[dict], *extra: str) -> list[list]:
    """Sides, frequencies and turning angles of the measured antenna stimuli, pooled over
    ``records``, then each ``extra`` per-stimulus record field alike."""
    columns = [[] for _ in range(3 + len(extra))]
    for r in records:
        n = len(r["turning_angles_deg"])
        fields = (r["turn_sides"], r["frequencies_hz"], r["turning_angles_deg"], *(r[f] for f in extra))
        for column, values in zip(columns, fields, strict=True):
            column += values[:n]
    return columns


def _stimulated_turns(records: list[dict], *extra: str) -> list[np.ndarray]:
    """Each measured antenna stimulus's frequency bin and turning angle in the stimulated
    direction (positive: the turn the antenna should give), pooled over ``records``, then each
    ``extra`` per-stimulus record field alike, as arrays."""
    sides, freqs, angles, *fields = _antenna_samples(records, *extra)
    bins = np.array([frequency_bin(f) for f in freqs], dtype=int)
    turns = np.array([turn_sign(side) * a for side, a in zip(sides, angles, strict=True)], dtype=float)
    return [bins, turns, *(np.array(f) for f in fields)]


def navigation_table_s1(records: list[dict], kp: float = TABLE_S1_KP, analysed_only: bool = True) -> list[dict]:
    """Table S1's rows from the navigations of ``kp`` (analysed ones unless told otherwise)."""
    chosen = [r for r in records if r["kp"] == kp and (not analysed_only or not r["excluded"])]
    return table_s1_rows(*_antenna_samples(chosen), OUTLIER_SD)


def table_s1_match(rows: list[dict]) -> dict:
    """Bins within the paper's band, and whether the means grow with frequency on both sides."""
    paper = {(r["side"], r["freq_low_hz"]): r for r in load_table_s1()}
    hits = 0
    for r in rows:
        p = paper[(r["side"], r["freq_low_hz"])]
        mean_ok = abs(r["mean_deg"] - p["mean_deg"]) <= MEAN_TOLERANCE_DEG
        sd_ok = abs(r["sd_deg"] / p["sd_deg"] - 1.0) <= SD_TOLERANCE
        r["paper_mean_deg"], r["paper_sd_deg"], r["match"] = p["mean_deg"], p["sd_deg"], bool(mean_ok and sd_ok)
        hits += r["match"]
    graded = all(
        np.all(np.diff([abs(r["mean_deg"]) for r in rows if r["side"] == side]) > 0) for side in ("left", "right")
    )
    return {"bins_matched": hits, "bins": len(rows), "graded": bool(graded)}


def navigation_turn(records: list[dict], kp: float = TABLE_S1_KP) -> float:
    """Mean turning angle in the stimulated direction over the analysed navigations of ``kp``
    (Table S1's stimuli pooled over sides and bins)."""
    _, turns = _stimulated_turns([r for r in records if r["kp"] == kp and not r["excluded"]])
    return float(np.mean(turns)) if len(turns) else math.nan


def elytra_gain(records: list[dict], kp: float | None = TABLE_S1_KP) -> dict:
    """Mean and SD of the per-stimulus elytra speed gain (mm/s) in the analysed navigations."""
    chosen = [r for r in records if not r["excluded"] and kp in (None, r["kp"])]
    gains = [g for r in chosen for g in r.get("elytra_gains_mm_s", [])]
    mean, sd = (float(np.mean(gains)), float(np.std(gains, ddof=1))) if len(gains) > 1 else (math.nan, math.nan)
    return {"mean_mm_s": mean, "sd_mm_s": sd, "n": len(gains), "beetles": len({r["beetle"] for r in chosen})}


ELYTRA_ANSWERS = tuple(a for a in ANSWERS if a not in (ANSWERS[STOPPED], ANSWERS[BACKED]))
"""The answers an elytra stimulus can get (a stop or a backward walk instead of a turn are the antenna's)."""


def elytra_by_answer(records: list[dict], kp: float = TABLE_S1_KP) -> list[dict]:
    """``elytra_gain``'s stimuli by what the beetle did with each (``response.ANSWERS``): per
    answer, how many stimuli, their share and their mean gain (mm/s), over the analysed
    navigations of ``kp``. A stimulus that meets a frozen or a missing response still enters
    Fig. 1F's mean with the speed change the beetle happened to make. Records from before
    answers were recorded give no rows."""
    chosen = [r for r in records if not r["excluded"] and r["kp"] == kp and "elytra_answers" in r]
    answers = np.array([a for r in chosen for a in r["elytra_answers"]], dtype=str)
    gains = np.array([g for r in chosen for g in r["elytra_gains_mm_s"]], dtype=float)
    if not len(gains):
        return []
    rows = []
    for name in ELYTRA_ANSWERS:
        here = answers == name
        mean = float(gains[here].mean()) if here.any() else math.nan
        rows.append({"answer": name, "n": int(here.sum()), "share_pct": 100.0 * float(here.mean()), "mean_mm_s": mean})
    return rows


def session_attenuation(records: list[dict]) -> dict:
    """Fig. S5A and S5B from the sweep: trials 1-4 against 9-12 of each beetle's session."""
    early = [r for r in records if r["trial"] in EARLY and not r["excluded"]]
    late = [r for r in records if r["trial"] in LATE and not r["excluded"]]

    def failure_pct(group):
        return 100.0 * sum(not r["success"] for r in group) / len(group) if group else math.nan

    per_bin = []
    pooled = ([], [])
    for k, (low, high) in enumerate(FREQUENCY_BINS_HZ):
        groups = []
        for g, group in enumerate((early, late)):
            _, freqs, angles = _antenna_samples(group)
            a = np.abs([x for f, x in zip(freqs, angles, strict=True) if frequency_bin(f) == k])
            mean, _, n = trimmed_stats(a, OUTLIER_SD)
            groups.append((mean, n))
            pooled[g].extend(a)
        per_bin.append({"freq_low_hz": low, "freq_high_hz": high, "early_deg": groups[0][0], "late_deg": groups[1][0]})
    smaller = sum(b["late_deg"] < b["early_deg"] for b in per_bin)
    if min(len(pooled[0]), len(pooled[1])) > 1:
        welch = stats.ttest_ind(pooled[1], pooled[0], equal_var=False, alternative="less")
        p = float(welch.pvalue)
    else:
        p = math.nan
    fe, fl = failure_pct(early), failure_pct(late)
    return {
        "failure_early_pct": fe,
        "failure_late_pct": fl,
        "failure_rise_points": fl - fe,
        "analysed": (len(early), len(late)),
        "turning_by_bin": per_bin,
        "bins_smaller_late": smaller,
        "pooled_welch_p": p,
    }


S5C_GROUP = 20
"""Fig. S5C plots the elytra response "in groups of twenty elytra stimuli"."""
PAPER_S5C_N = (52, 64)
"""Fig. S5C's data points per group (52 <= n <= 64)."""


def elytra_attenuation(records: list[dict]) -> dict:
    """Fig. S5C from the sweep: the elytra speed gain over each beetle's session. Read as the
    paper's caption words it: every beetle's elytra stimuli numbered in the order they came
    (its analysed trials in session order, every Kp), pooled over beetles in groups of twenty
    by that number (stimuli 1-20, 21-40, ...): per group n, mean ± SD, and the share of them the
    beetle answered (answered or woke; records without ``elytra_answers`` give NaN) with their
    mean gain alone. The trend is the Spearman correlation of the gain with the stimulus's
    number over every measured stimulus (one-sided: falling). The caption's 52-64 points per
    group are fewer than 20 x 19 beetles, so the paper kept only some of each group's stimuli;
    which is not stated."""
    order = sorted((r for r in records if not r["excluded"]), key=lambda r: (r["beetle"], r["trial"]))
    index, gains, answers = [], [], []
    for _, session in itertools.groupby(order, key=lambda r: r["beetle"]):
        start = len(gains)
        for r in session:
            g = r.get("elytra_gains_mm_s", [])
            gains.extend(g)
            answers.extend(r.get("elytra_answers", [""] * len(g)))
        index.extend(range(len(gains) - start))
    index, gains, answers = np.asarray(index, dtype=int), np.asarray(gains, dtype=float), np.asarray(answers, dtype=str)
    known = answers != ""
    groups = []
    for k in range(int(index.max()) // S5C_GROUP + 1 if len(index) else 0):
        here = index // S5C_GROUP == k
        a = gains[here]
        answering = here & np.isin(answers, ANSWERING)
        share = 100.0 * answering.sum() / (here & known).sum() if (here & known).any() else math.nan
        first = k * S5C_GROUP + 1
        groups.append(
            {
                "first": first,
                "last": first + S5C_GROUP - 1,
                "n": len(a),
                "mean_mm_s": float(a.mean()),
                "sd_mm_s": float(a.std(ddof=1)) if len(a) > 1 else math.nan,
                "answering_pct": float(share),
                "answering_mean_mm_s": float(gains[answering].mean()) if answering.any() else math.nan,
            }
        )
    if len(gains) > 2:
        trend = stats.spearmanr(index, gains, alternative="less")
        rho, p = float(trend.statistic), float(trend.pvalue)
    else:
        rho, p = math.nan, math.nan
    return {"groups": groups, "spearman_rho": rho, "spearman_p": p, "stimuli": len(gains)}


def stimuli_per_decision(records: list[dict]) -> dict[float, dict]:
    """Per t_update, over the analysed successful trials: stimuli per decision, all and antenna."""
    out = {}
    for t_update in T_UPDATES:
        wins = [r for r in records if r["t_update"] == t_update and r["success"] and not r["excluded"]]
        decisions = [max(math.ceil(r["navigation_time_s"] / t_update - 1e-9), 1) for r in wins]
        all_ = [r["control_effort"] / d for r, d in zip(wins, decisions, strict=True)]
        antenna = [len(r["frequencies_hz"]) / d for r, d in zip(wins, decisions, strict=True)]
        out[t_update] = {
            "all": float(np.mean(all_)) if wins else math.nan,
            "antenna": float(np.mean(antenna)) if wins else math.nan,
            "n": len(wins),
        }
    return out


RUN_GROUPS = (("first of a run", 1, 1), ("second", 2, 2), ("third or later", 3, 10**9))
"""A stimulus's place in its run of consecutive stimuli on one antenna (``protocol``)."""
OUTCOME_GROUPS = (("trial reached", True), ("trial failed", False))
SMALL_TURN_DEG = 5.0
"""A turn under 5° in the stimulated direction counts as small (literature.md: Table S1's spread,
taken as normal, already holds 4-14 % of them)."""


def _group_row(label: str, turns) -> dict:
    a = np.asarray(turns, dtype=float)
    return {
        "group": label,
        "n": len(a),
        "mean_deg": float(a.mean()) if len(a) else math.nan,
        "small_pct": float(100.0 * np.mean(a < SMALL_TURN_DEG)) if len(a) else math.nan,
    }


def turning_by_run_position(
    records: list[dict], kp: float | None = TABLE_S1_KP, analysed_only: bool = True
) -> list[dict]:
    """Per frequency bin, over the navigations of ``kp`` (every Kp if None; analysed ones unless
    told otherwise): the turning angle in the stimulated direction (positive: the turn the
    antenna should give), untrimmed, by the stimulus's place in its one-sided run and by how the
    trial ended (records without run positions, from before they were recorded, give no rows)."""
    chosen = [
        r
        for r in records
        if (kp is None or r["kp"] == kp) and (not analysed_only or not r["excluded"]) and "turn_run_positions" in r
    ]

    bins, turns, positions = _stimulated_turns(chosen, "turn_run_positions")
    if not len(turns):
        return []
    ends = [
        (label, _stimulated_turns([r for r in chosen if r["success"] == won], "turn_run_positions"))
        for label, won in OUTCOME_GROUPS
    ]
    rows = []
    for k, (low, high) in enumerate(FREQUENCY_BINS_HZ):
        groups = [
            _group_row(label, turns[(bins == k) & (positions >= lo) & (positions <= hi)])
            for label, lo, hi in RUN_GROUPS
        ]
        groups += [_group_row(label, t[b == k]) for label, (b, t, _) in ends]
        rows.append({"freq_low_hz": low, "freq_high_hz": high, "groups": groups})
    return rows


ANSWERING = (ANSWERS[ANSWERED], ANSWERS[WOKE])
"""The answers that give a turn: Table S1's stimuli had the beetle respond, at some strength."""
ANTENNA_ANSWERS = tuple(a for a in ANSWERS if a != ANSWERS[FEIGNED])
"""The answers an antenna stimulus can get (feigning is set off by the elytra's)."""


def turning_by_answer(records: list[dict], kp: float = TABLE_S1_KP) -> list[dict]:
    """Per frequency bin, over the analysed navigations of ``kp``: how many measured antenna
    stimuli each answer (``response.ANSWERS``) took, and the turning angle in the stimulated
    direction (both antennae, ±2.7 SD trimmed) over all of them, as the paper pooled them, and
    over the answering ones alone. Records from before answers were recorded give no rows."""
    chosen = [r for r in records if r["kp"] == kp and not r["excluded"] and "turn_answers" in r]
    bins, turns, answers = _stimulated_turns(chosen, "turn_answers")
    if not len(turns):
        return []
    rows = []
    for k, (low, high) in enumerate(FREQUENCY_BINS_HZ):
        here = bins == k
        answering = here & np.isin(answers, ANSWERING)
        (mean, sd, n), (a_mean, a_sd, a_n) = (trimmed_stats(turns[m], OUTLIER_SD) for m in (here, answering))
        rows.append(
            {
                "freq_low_hz": low,
                "freq_high_hz": high,
                "n": int(here.sum()),
                "answers": {name: int(np.sum(here & (answers == name))) for name in ANTENNA_ANSWERS},
                "all": {"mean_deg": mean, "sd_deg": sd, "n": n},
                "answering": {"mean_deg": a_mean, "sd_deg": a_sd, "n": a_n},
            }
        )
    return rows


LONG_RUN_FROM = 5
"""``unilateral_answers`` reads a one-sided run from its fifth stimulus on: by then the
controller has called for the same antenna four times without the beetle turning enough."""


def unilateral_answers(records: list[dict]) -> dict:
    """What the beetles did with the stimuli deep in the runs that excluded their trials (2.5: 15
    or more in a row on one antenna): over every Kp, the stimuli from ``LONG_RUN_FROM`` on in
    a run, the share of each answer and their mean turn in the stimulated direction."""
    chosen = [r for r in records if r["exclusion"] == "unilateral" and "turn_answers" in r]
    _, turns, answers, positions = _stimulated_turns(chosen, "turn_answers", "turn_run_positions")
    deep = positions >= LONG_RUN_FROM
    answers, turns = answers[deep], turns[deep]
    n = len(answers)
    return {
        "trials": len(chosen),
        "stimuli": n,
        "answers_pct": {name: 100.0 * float(np.mean(answers == name)) if n else math.nan for name in ANTENNA_ANSWERS},
        "mean_turn_deg": float(turns.mean()) if n else math.nan,
    }


def summary(records: list[dict]) -> dict:
    """Everything above, JSON-ready, for a sweep's ``summary.json`` and report."""
    rows = navigation_table_s1(records)
    won = navigation_table_s1([r for r in records if r["success"]])
    return {
        "table_s1_kp_0.5": rows,
        "table_s1_match": table_s1_match(rows),
        "table_s1_kp_0.5_successful": won,
        "table_s1_match_successful": table_s1_match(won),
        "elytra_gain_kp_0.5": elytra_gain(records),
        "elytra_by_answer_kp_0.5": elytra_by_answer(records),
        "session_attenuation": session_attenuation(records),
        "elytra_attenuation": elytra_attenuation(records),
        "stimuli_per_decision": {str(k): v for k, v in stimuli_per_decision(records).items()},
        "turning_by_run_position": turning_by_run_position(records),
        "turning_by_answer": turning_by_answer(records),
        "unilateral_answers": unilateral_answers(records),
        "timeouts": sum(r["outcome"] == "timeout" for r in records),
        "failures": sum(not r["success"] for r in records),
    }


def summary_md(s: dict) -> str:
    """The summary as the report's section."""
    m = s["table_s1_match"]
    lines = [
        "Table S1 measured as the paper measured it: turning angles of the analysed Kp 0.5 navigations, per",
        f"antenna and bin, ±{OUTLIER_SD} SD trimmed (`experiments/responses.py`). A bin matches when its mean is",
        f"within ±{MEAN_TOLERANCE_DEG}° and its SD within ±{100 * SD_TOLERANCE:.0f} % of the paper's: "
        f"**{m['bins_matched']}/{m['bins']}** bins; means {'grow' if m['graded'] else 'do not grow'} with "
        "frequency on both sides.",
        *_successful_md(s),
        "",
        "| antenna | bin (Hz) | simulated mean ± SD (°) | n | paper mean ± SD (°) | match |",
        "|---|---|---|---|---|---|",
    ]
    for r in s["table_s1_kp_0.5"]:
        lines.append(
            f"| {r['side']} | {r['freq_low_hz']}-{r['freq_high_hz']} | {r['mean_deg']:.1f} ± {r['sd_deg']:.1f} | "
            f"{r['n']} | {r['paper_mean_deg']:.1f} ± {r['paper_sd_deg']:.1f} | {'yes' if r['match'] else '**no**'} |"
        )
    e, a = s["elytra_gain_kp_0.5"], s["session_attenuation"]
    lines += [
        "",
        "| measure | simulated | paper |",
        "|---|---|---|",
        f"| elytra speed gain, Kp 0.5 navigations (0.5 s after onset minus 0.5 s before) | "
        f"{e['mean_mm_s']:.1f} ± {e['sd_mm_s']:.1f} mm/s (n {e['n']}) | ~{PAPER_ELYTRA_GAIN_MM_S:.0f} mm/s (Fig. 1F) |",
        f"| failures, trials 1-4 → 9-12 (analysed) | {a['failure_early_pct']:.0f} → {a['failure_late_pct']:.0f} % "
        f"({a['failure_rise_points']:+.0f} points) | +~{PAPER_S5A_RISE_POINTS:.0f} points (Fig. S5A) |",
        "| turning angle per bin, trials 1-4 → 9-12 (°) | "
        + " / ".join(f"{b['early_deg']:.1f} → {b['late_deg']:.1f}" for b in a["turning_by_bin"])
        + f"; smaller late in {a['bins_smaller_late']}/4, pooled Welch p {a['pooled_welch_p']:.3g} | "
        "smaller late, p < 0.05 (Fig. S5B) |",
        *_s5c_md(s.get("elytra_attenuation")),
    ]
    for t_update, d in s["stimuli_per_decision"].items():
        low, high = PAPER_STIMULI_PER_DECISION[float(t_update)]
        lines.append(
            f"| stimuli per decision, t_update {t_update} (antenna only) | {d['all']:.2f} ({d['antenna']:.2f}) | "
            f"{low:.2f}-{high:.2f} (Table S2) |"
        )
    lines.append(f"| failures that are time-outs | {s['timeouts']} of {s['failures']} | not reported |")
    lines += _elytra_answers_md(s.get("elytra_by_answer_kp_0.5") or [])
    by_run = s.get("turning_by_run_position") or []
    if by_run:
        labels = [g["group"] for g in by_run[0]["groups"]]
        lines += [
            "",
            "Where the grading goes: turning angle in the stimulated direction (both antennae, untrimmed) by the",
            "stimulus's place in its run of consecutive stimuli on one antenna, and by how the analysed trial",
            f"ended; mean (n, % under {SMALL_TURN_DEG:.0f}°). The controller calls for the same antenna again, at a",
            "higher frequency, when the beetle has not turned, so a beetle that does not answer fills the",
            "high bins; the paper's Table S1 pools all of them.",
            "",
            "| bin (Hz) | " + " | ".join(labels) + " |",
            "|---|" + "---|" * len(labels),
        ]
        for row in by_run:
            cells = [
                "-" if not g["n"] else f"{g['mean_deg']:.1f}° ({g['n']}, {g['small_pct']:.0f} %)" for g in row["groups"]
            ]
            lines.append(f"| {row['freq_low_hz']}-{row['freq_high_hz']} | " + " | ".join(cells) + " |")
    lines += _answers_md(s.get("turning_by_answer") or [])
    u = s.get("unilateral_answers") or {}
    if u.get("stimuli"):
        shares = ", ".join(f"{name} {pct:.0f} %" for name, pct in u["answers_pct"].items() if pct >= 0.5)
        lines += [
            "",
            f"In the {u['trials']} trials excluded for a run of {UNILATERAL_LIMIT} or more stimuli on one antenna,",
            f"the {u['stimuli']} stimuli from the {LONG_RUN_FROM}th of a run on: {shares};",
            f"mean turn in the stimulated direction {u['mean_turn_deg']:.1f}°.",
        ]
    return "\n".join(lines)


def _successful_md(s: dict) -> list[str]:
    """The same table's score over the successful navigations alone, a paragraph of its own
    (summaries written before it have none)."""
    if "table_s1_match_successful" not in s:
        return []
    w = s["table_s1_match_successful"]
    n_all, n_won = (sum(r["n"] for r in s[key]) for key in ("table_s1_kp_0.5", "table_s1_kp_0.5_successful"))
    top = " / ".join(f"{r['mean_deg']:.1f}°" for r in s["table_s1_kp_0.5_successful"] if r["freq_low_hz"] == 33)
    return [
        "",
        f"Over the successful navigations alone: **{w['bins_matched']}/{w['bins']}** bins (33-40 Hz {top}), means "
        f"{'grow' if w['graded'] else 'do not grow'}; {n_won} turns measured against {n_all} over all analysed ones",
        f"and the paper's {PAPER_TABLE_S1_STIMULI}, which its Table S2 implies for the successful ones "
        "(`PAPER_TABLE_S1_STIMULI`).",
    ]


def _s5c_md(c: dict | None) -> list[str]:
    """Fig. S5C's row of the measures' table (summaries written before it have none)."""
    shown = s5c_shown(c) if c else []
    if not shown:
        return []
    means = " / ".join(f"{g['mean_mm_s']:.1f}" for g in shown)
    ns = ", ".join(str(g["n"]) for g in shown)
    answered = " / ".join(f"{g['answering_pct']:.0f} % ({g['answering_mean_mm_s']:.1f})" for g in shown)
    return [
        f"| elytra speed gain per {S5C_GROUP} elytra stimuli of a session, 1-{S5C_GROUP} → "
        f"{shown[-1]['first']}-{shown[-1]['last']} (analysed, every Kp; groups of {PAPER_S5C_N[0]} or more; mm/s) | "
        f"{means} (n {ns}); Spearman ρ {c['spearman_rho']:+.2f}, p {c['spearman_p']:.2g}; answered share (their "
        f"gain): {answered} | falls (Fig. S5C; {PAPER_S5C_N[0]}-{PAPER_S5C_N[1]} points per group) |"
    ]


def s5c_shown(c: dict) -> list[dict]:
    """The Fig. S5C groups a report and the figure show: those of at least the paper's fewest
    points per group (``PAPER_S5C_N``), so that a group is not one beetle's."""
    return [g for g in c["groups"] if g["n"] >= PAPER_S5C_N[0]]


def _elytra_answers_md(rows: list[dict]) -> list[str]:
    """The elytra gain by the beetle's answer, the most common first: a sentence under the measures' table."""
    seen = sorted((r for r in rows if r["n"]), key=lambda r: -r["n"])
    if not seen:
        return []
    parts = [f"{r['answer']} {r['share_pct']:.1f} % ({r['mean_mm_s']:.1f} mm/s)" for r in seen]
    return [
        "",
        f"The elytra gain by what the beetle did with each of the {sum(r['n'] for r in seen)} stimuli "
        f"(`response.ANSWERS`; share, mean gain): {'; '.join(parts)}.",
    ]


def _answers_md(rows: list[dict]) -> list[str]:
    """The report's table of what the beetle did with the stimuli Table S1 is measured on."""
    if not rows:
        return []
    paper = {(r["side"], r["freq_low_hz"]): r for r in load_table_s1()}
    names = list(rows[0]["answers"])
    lines = [
        "",
        "What the beetle did with those stimuli (`response.ANSWERS`; analysed Kp 0.5 navigations, both",
        "antennae): the share of each answer per bin, and the turning angle in the stimulated direction",
        f"(±{OUTLIER_SD} SD trimmed) over all of them, as the paper pooled them, beside the answering ones",
        "(answered or woke) alone. A stimulus the beetle does not answer still enters Table S1 with the",
        "heading change it happened to make.",
        "",
        "| bin (Hz) | n | "
        + " | ".join(names)
        + " | turn, all (°) | turn, answering only (°) | paper, left / right (°) |",
        "|---|---|" + "---|" * len(names) + "---|---|---|",
    ]
    for r in rows:
        shares = [f"{100.0 * r['answers'][a] / r['n']:.0f} %" if r["n"] else "-" for a in names]
        turns = [
            f"{t['mean_deg']:.1f} ± {t['sd_deg']:.1f} ({t['n']})" if t["n"] else "-" for t in (r["all"], r["answering"])
        ]
        left, right = (paper[(side, r["freq_low_hz"])] for side in ("left", "right"))
        both = f"{abs(left['mean_deg']):.1f} ± {left['sd_deg']:.1f} / {right['mean_deg']:.1f} ± {right['sd_deg']:.1f}"
        lines.append(
            f"| {r['freq_low_hz']}-{r['freq_high_hz']} | {r['n']} | "
            + " | ".join(shares)
            + " | "
            + " | ".join(turns)
            + f" | {both} |"
        )
    return lines
