"""``beetle-sim report``: a finished sweep's outputs written again from its records.

A sweep folder keeps every trial's record (``records/``) and the configuration that ran them
(``sweep.json``). The analysis (Table S2, the findings, the responses measured in the
navigations, the figures) reads those records only, so a change to the analysis does not need
the simulation run again: this command writes ``table_s2.csv``, ``comparison.md``,
``report.md``, the figures and ``summary.json`` anew, with this version's analysis. It simulates
nothing, and it refuses a sweep that is not finished (``beetle-sim sweep`` with the same
arguments finishes it) or whose records are not all of its own configuration.

The records' digest says which simulator wrote them. When it is not this one (another version,
source or model files), the report says so: its analysis is this version's, while its
assumptions table describes this version's parameters, which need not be those that ran.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from beetle_sim import jsonio
from beetle_sim.experiments import report
from beetle_sim.experiments.sweep import load_finished

INVOCATION = ("trials_run", "wall_s", "workers", "ray_address", "simulated_per_wall_s")
"""What ``summary.json`` says of the sweep's last invocation, carried into the new one (the
report tells it only when all of it is there)."""


def register(sub, common: argparse.ArgumentParser) -> None:
    p = sub.add_parser(
        "report", parents=[common], help="write a finished sweep's table, report and figures again from its records"
    )
    p.add_argument("dir", type=Path, help="a sweep folder (its sweep.json and records/)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> dict:
    config, digest, records = load_finished(args.dir)
    summary_path = args.dir / "summary.json"
    try:
        before = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    except json.JSONDecodeError as err:
        raise ValueError(f"{summary_path}: not JSON ({err}); remove it to report without it") from None
    current = config.digest()
    simulator = (
        "this simulator"
        if digest == current
        else f"another simulator (digest {digest}; this one's {current}: another version, source or model files), "
        "so the assumptions table below is this version's and need not be what ran"
    )
    info = {
        "trials": len(records),
        "simulated_s": sum(r["navigation_time_s"] for r in records),
        **{k: before[k] for k in INVOCATION if k in before},  # none without a summary: no invocation to tell
        "rewritten": f"Written again from the records by `beetle-sim report`; they were simulated by {simulator}.",
    }
    result = report.write_sweep_outputs(records, config, args.dir, info)
    result.update({**info, "config": config.to_dict()})
    # What only `sweep` writes (its --vary and --posterior-draws tables) stays as it was: each
    # variant's folder is a sweep of its own, to report on by itself.
    result = {**before, **result}
    (args.dir / "summary.json").write_text(jsonio.dumps(result, indent=1) + "\n")
    print(info["rewritten"])
    print(report.table_s2_text(result["table_s2"]))
    print(f"wrote {args.dir}/table_s2.csv, comparison.md, report.md, summary.json and {len(result['figures'])} figures")
    return result
