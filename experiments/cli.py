"""The ``beetle-sim`` command line. Each subcommand lives in its own module and registers here.

Every subcommand takes ``--json``: its result is then printed as one JSON object on the last
line of stdout, after the human-readable lines, so scripts can read it with ``tail -n 1``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from beetle_sim import jsonio
from beetle_sim.experiments import (
    assets_cmd,
    bench,
    calibrate_behaviour,
    calibrate_cmd,
    characterize,
    compare_cmd,
    evaluate,
    fit_cmd,
    profile_cmd,
    render_cmd,
    run_cmd,
    sweep_cmd,
    train,
    validate,
    walk,
)

COMMANDS = (
    sweep_cmd,
    run_cmd,
    train,
    evaluate,
    compare_cmd,
    validate,
    walk,
    characterize,
    fit_cmd,
    profile_cmd,
    calibrate_behaviour,
    calibrate_cmd,
    render_cmd,
    bench,
    assets_cmd,
)
"""One module per verb, in the order ``beetle-sim --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="beetle-sim", description=__doc__.splitlines()[0])
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--json", action="store_true", help="print the result as JSON on the last line")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub, common)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    run: Callable[[argparse.Namespace], dict] = args.run
    try:
        result = run(args)
    except ValueError as err:  # bad input: a clear message, no traceback
        parser.exit(2, f"beetle-sim {args.command}: error: {err}\n")
    except OSError as err:  # a file or folder that cannot be read or written: say which
        where = f" {err.filename}:" if err.filename else ""
        parser.exit(2, f"beetle-sim {args.command}: error:{where} {err.strerror or err}\n")
    except KeyboardInterrupt:  # long jobs keep what they finished (records, checkpoints)
        parser.exit(130, f"beetle-sim {args.command}: interrupted; rerun the same command to resume\n")
    if args.json:
        sys.stdout.write(jsonio.dumps(result, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
