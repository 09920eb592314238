"""Table S1 from a sweep's Kp 0.5 navigations under two readings of "the Kp 0.50 navigations":

    .venv/bin/python tools/table_s1_readings.py SWEEP_DIR [SWEEP_DIR ...]

``analysed``: every analysed navigation (what every sweep report and issue 12's Done-when 6
score); ``successful``: the successful ones only. For each: trials, beetles, measured antenna
stimuli (the paper's Fig. 1E: N = 16 beetles, n = 859 stimuli), bins matched and the top bins'
means. Then what the paper's Table S2 implies for n under each reading, bridged by the sweep's
own share of antenna stimuli among all stimuli and its measured antenna stimuli per failed
analysed trial (Table S2 gives success rates and stimuli per successful trial; analysed trials
per pair are 14-20, 157 over the nine, so 17.4 on average). Reads the sweep's records; writes
nothing.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from beetle_sim.experiments.analysis import load_paper_table_s2
from beetle_sim.experiments.responses import (
    PAPER_TABLE_S1_STIMULI,
    TABLE_S1_KP,
    navigation_table_s1,
    table_s1_match,
)
from beetle_sim.experiments.sweep import read_records

ANALYSED_PER_PAIR = 157 / 9


def _reading(chosen: list[dict]) -> dict:
    rows = navigation_table_s1(chosen, TABLE_S1_KP, analysed_only=False)
    match = table_s1_match(rows)
    top = {r["side"]: round(r["mean_deg"], 1) for r in rows if r["freq_low_hz"] == 33}
    return {
        "trials": len(chosen),
        "beetles": len({r["beetle"] for r in chosen}),
        "measured_antenna_stimuli": sum(len(r["turning_angles_deg"]) for r in chosen),
        "stimuli": sum(r["control_effort"] for r in chosen),
        "bins_matched": match["bins_matched"],
        "graded": match["graded"],
        "top_bin_mean_deg": top,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", type=Path)
    args = parser.parse_args()
    paper = [r for r in load_paper_table_s2() if r["kp"] == TABLE_S1_KP]
    paper_wins = sum(r["success_rate_pct"] / 100 * ANALYSED_PER_PAIR for r in paper)
    paper_win_stimuli = sum(
        r["success_rate_pct"] / 100 * ANALYSED_PER_PAIR * r["control_effort_stimuli"] for r in paper
    )
    paper_failed = len(paper) * ANALYSED_PER_PAIR - paper_wins
    for sweep in args.sweeps:
        records = [r for f in sorted((sweep / "records").glob("*.jsonl")) for r in read_records(f)]
        analysed = [r for r in records if r["kp"] == TABLE_S1_KP and not r["excluded"]]
        successful = [r for r in analysed if r["success"]]
        readings = {"analysed": _reading(analysed), "successful": _reading(successful)}
        wins, fails = readings["successful"], [r for r in analysed if not r["success"]]
        share = wins["measured_antenna_stimuli"] / max(wins["stimuli"], 1)
        per_failed = sum(len(r["turning_angles_deg"]) for r in fails) / max(len(fails), 1)
        implied_successful = share * paper_win_stimuli
        implied = {
            "successful": round(implied_successful),
            "analysed": round(implied_successful + per_failed * paper_failed),
            "paper": PAPER_TABLE_S1_STIMULI,
            "bridge": {"antenna_share": round(share, 3), "measured_per_failed_trial": round(per_failed, 1)},
        }
        print(json.dumps({"sweep": str(sweep), **readings, "paper_n_implied": implied}))


if __name__ == "__main__":
    main()
