"""``beetle-sim profile``: how well Table S1 allows each value of an assumed response parameter
(profile likelihood, the turning parameters refitted at each value)."""

from __future__ import annotations

import argparse
from dataclasses import replace

from beetle_sim import jsonio
from beetle_sim.characterization import CharacterizationProtocol
from beetle_sim.experiments.options import MAX_MONTE_CARLO_BEETLES, add_seed, output_folder, parse_vary
from beetle_sim.fit import profile_likelihood, stored_realisation
from beetle_sim.response import ResponseParams


def register(sub, common: argparse.ArgumentParser) -> None:
    q = sub.add_parser(
        "profile",
        parents=[common],
        help="how well Table S1 allows each value of an assumed response parameter (profile likelihood)",
    )
    q.add_argument("--param", required=True, metavar="PARAM=V1,V2,...", help="an assumed ResponseParams field")
    q.add_argument(
        "--with",
        dest="fixed",
        action="append",
        default=[],
        metavar="PARAM=VALUE",
        help="hold another assumption at this value throughout (repeatable)",
    )
    q.add_argument("--beetles", type=int, default=400, help="Monte-Carlo beetles of the likelihood")
    add_seed(q)
    q.add_argument(
        "--turn-window",
        type=float,
        default=None,
        help="seconds after onset over which a turning angle is measured (default: the characterisation's 0.6)",
    )
    q.add_argument("--out", type=output_folder, required=True)
    q.set_defaults(run=run_profile)


def _checked(config, flag: str, **changes):
    """``replace(config, **changes)``, its error prefixed with the flag that asked for the change."""
    try:
        return replace(config, **changes)
    except ValueError as err:
        raise ValueError(f"{flag}: {err}") from None


def run_profile(args: argparse.Namespace) -> dict:
    if not 10 <= args.beetles <= MAX_MONTE_CARLO_BEETLES:
        raise ValueError(f"--beetles must be in [10, {MAX_MONTE_CARLO_BEETLES}], got {args.beetles}")
    [(name, values)] = parse_vary([args.param], "--param", capture=False)
    fixed = {}
    for item in parse_vary(args.fixed, "--with", capture=False):
        if len(item[1]) != 1 or item[0] == name:
            raise ValueError(f"--with takes one value of another parameter, got {item[0]}={item[1]}")
        fixed[item[0]] = item[1][0]
    # Every value is checked before any work, each error naming the flag that set it.
    params = ResponseParams()
    for key, value in fixed.items():
        params = _checked(params, f"--with {key}={value:g}", **{key: value})
    for value in values:
        _checked(params, f"--param {name}={value:g}", **{name: value})
    protocol = CharacterizationProtocol()
    if args.turn_window is not None:
        protocol = _checked(protocol, "--turn-window", turn_window_s=args.turn_window)
    realisation, elytra = stored_realisation()
    default = getattr(ResponseParams(), name)
    if default not in values:
        values = sorted([*values, default])
    rows = profile_likelihood(name, values, params, realisation, elytra, args.beetles, args.seed, protocol)
    lines = [
        f"# Profile likelihood of `{name}` against Table S1",
        "",
        f"At each value the turning parameters are refitted (`beetle-sim fit`'s likelihood, {args.beetles} "
        f"Monte-Carlo beetles, turning angles over {protocol.turn_window_s:g} s after onset, the body's stored "
        "realisation curve"
        + "".join(f", `{k}` = {v:g}" for k, v in fixed.items())
        + "). LR: twice the rise of the negative "
        "log-likelihood over the lowest row; p: its χ²(1) tail (how strongly Table S1 argues against the value).",
        "",
        "| value | negative log-likelihood | LR | p | worst cell SD, fit / paper (deg) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        worst = max(r["cells"], key=lambda c: abs(c["fit_sd_deg"] / c["paper_sd_deg"] - 1.0))
        mark = " (default)" if r["value"] == default else ""
        lines.append(
            f"| {r['value']:g}{mark} | {r['negative_log_likelihood']:.2f} | {r['likelihood_ratio']:.2f} | "
            f"{r['p_value']:.3g} | {worst['side']} {worst['freq_low_hz']}-{worst['freq_high_hz']} Hz: "
            f"{worst['fit_sd_deg']:.2f} / {worst['paper_sd_deg']:.2f} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "profile.md").write_text("\n".join(lines) + "\n")
    (args.out / "profile.json").write_text(jsonio.dumps({"param": name, "rows": rows}, indent=1) + "\n")
    print("\n".join(lines[-len(rows) - 2 :]))
    print(f"wrote {args.out}/profile.md and profile.json")
    return {"param": name, "rows": [{k: v for k, v in r.items() if k != "cells"} for r in rows]}
