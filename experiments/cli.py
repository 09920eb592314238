"""The ``beetle-sim`` command line. Each subcommand lives in its own module and registers here.

Every subcommand takes ``--json``: its result is then printed as one JSON object on the last
line of stdout, after the human-readable lines, so scripts can read it with ``tail -n 1``.
"""

from __future__ import annotations

import argparse
import os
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
    report_cmd,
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
    report_cmd,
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


def console() -> None:
    """The ``beetle-sim`` program: ``main``, and after Ctrl-C on a run that used Ray an exit that
    skips the C-level exit handlers. Ray 2.61's own (``CoreWorkerProcess::HandleAtExit``) frees
    the driver's core worker while its event thread may still run a periodic metrics task, and
    the process then dies of SIGSEGV instead of exiting 130 (about one interrupted run in five
    here: ``tools/ctrl_c_repeat.py``). Ray is shut down first, as the normal exit would (a no-op
    if the command already did); what the command wrote is closed by then, records fsynced."""
    try:
        code = main()
    except SystemExit as stop:
        if stop.code == 130 and "ray" in sys.modules:
            import ray

            ray.shutdown()
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(130)
        raise
    raise SystemExit(code)


if __name__ == "__main__":
    console()
