"""Command-line options shared by the subcommands, defined once: their defaults come from the
config dataclasses and their checks run at parse time, so an error names the flag and the range."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from beetle_sim.beetle import BACKENDS
from beetle_sim.envs.task import DECISION_CLOCKS
from beetle_sim.experiments.protocol import SweepConfig

MAX_WORKERS = 64
MAX_BEETLE_ID = 9_999
"""A sweep has at most 10,000 beetles (``SweepConfig``)."""
MAX_MONTE_CARLO_BEETLES = 100_000
"""Monte-Carlo beetles of the fit's likelihood at most (memory grows with them)."""


def _bounded(kind: type, what: str, low, high):
    shown = f"[{low}, {high}]" if kind is int else f"[{low:g}, {high:g}]"

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what} in {shown}, got {text!r}") from None
        if not low <= value <= high:  # also refuses NaN
            raise argparse.ArgumentTypeError(f"must be {what} in {shown}, got {text}")
        return value

    return parse


def bounded_int(low: int, high: int):
    """An argparse type: an integer in [low, high] (argparse names the flag in its error)."""
    return _bounded(int, "an integer", low, high)


def bounded_float(low: float, high: float):
    """An argparse type: a finite number in [low, high] (NaN refused; argparse names the flag)."""
    return _bounded(float, "a number", low, high)


SEED_MAX = 2**63 - 1
"""Seeds are non-negative (numpy's SeedSequence) and fit in a signed 64-bit integer."""


def add_seed(parser: argparse.ArgumentParser, flag: str = "--seed", default: int = 0, help: str | None = None) -> None:
    """A seed option, checked at parse time so the error names the flag."""
    parser.add_argument(flag, type=bounded_int(0, SEED_MAX), default=default, help=help)


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def output_folder(text: str) -> Path:
    """An argparse type: a folder to write into (made if missing), refused at parse time if it is
    a file or it, or the nearest existing folder above it, is not writable."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    existing = _nearest_existing(path.absolute())
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"{text} cannot be made: {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text} is not writable ({existing})")
    return path


def output_file(text: str) -> Path:
    """An argparse type: a file to write, refused at parse time if it is a folder or cannot be made."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    output_folder(str(path.parent))
    return path


DEFAULT_WORKERS = 2
"""``--workers`` when not given: the two cores of the machine this project is measured on."""


def add_workers(parser: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--address``: where the command's parallel work runs (``executor``)."""
    parser.add_argument(
        "--workers",
        type=bounded_int(1, MAX_WORKERS),
        default=DEFAULT_WORKERS,
        help=f"Ray workers of an embedded local Ray instance (default {DEFAULT_WORKERS}); 1 runs in this process, "
        "without Ray",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="join the running Ray cluster at this address (ray start --head prints it) instead; "
        "default: $RAY_ADDRESS if set",
    )


def add_no_figures(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--no-figures",
        dest="figures",
        action="store_false",
        help="write the tables and the report but draw no figures (~2 s a sweep; headless batches "
        "of runs); the same command again without it draws them and runs no trial again",
    )


def executor(args: argparse.Namespace):
    """The ``Executor`` of a command's ``--workers`` and ``--address`` (Ray starts on first use)."""
    from beetle_sim.executor import Executor

    return Executor(args.workers, args.address)


def add_backend(parser: argparse.ArgumentParser, default: str = "physics") -> None:
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default=default,
        help=f"the body: physics (the MuJoCo hexapod) or reduced (planar kinematics); default {default}",
    )


def add_profile(parser: argparse.ArgumentParser) -> None:
    """``--profile``: which beetle model the command builds (``beetle_sim.profiles``)."""
    from beetle_sim.profiles import DEFAULT_PROFILE, PROFILES

    parser.add_argument(
        "--profile",
        choices=PROFILES,
        default=DEFAULT_PROFILE,
        help=f"the beetle model: s1 (Table S1 fit, steady walker), prior (issue-12 mechanisms at their "
        f"literature medians) or calibrated; default {DEFAULT_PROFILE}",
    )


def add_controller_settings(parser: argparse.ArgumentParser) -> None:
    """--lookahead-mm and --steer-threshold-deg: the P-controller's settings the paper leaves open
    or states once (defaults and ranges ``SweepConfig``'s)."""
    parser.add_argument(
        "--lookahead-mm",
        type=bounded_float(1.0, 1000.0),
        default=SweepConfig.lookahead_mm,
        help="radius of the carrot-chasing circle (the paper gives none; an assumption, default %(default)g mm)",
    )
    parser.add_argument(
        "--steer-threshold-deg",
        type=bounded_float(0.0, 180.0),
        default=SweepConfig.steer_threshold_deg,
        help="|theta| above which the controller steers, else the elytra (the paper's %(default)g; sensitivity)",
    )


def add_design(parser: argparse.ArgumentParser) -> None:
    """--beetles and --trials of the replication design, defaults from ``SweepConfig``."""
    parser.add_argument("--beetles", type=int, default=SweepConfig.beetles, help="virtual beetles")
    parser.add_argument("--trials", type=int, default=SweepConfig.trials, help="trials per beetle")
    parser.add_argument(
        "--decision-clock",
        choices=DECISION_CLOCKS,
        default=SweepConfig.decision_clock,
        help="after_train: the next decision t_update after the stimulus train ends (Table S2's "
        f"stimuli per decision); fixed: every t_update from onset; default {SweepConfig.decision_clock}",
    )


def parse_vary(items: list[str], flag: str = "--vary", capture: bool = True) -> list[tuple[str, list[float]]]:
    """``PARAM=V1,V2,...`` items of a model-parameter option (errors name ``flag``): ResponseParams
    fields, and with ``capture`` MocapParams fields too."""
    from beetle_sim.profiles import model_field_names

    names, capture_names = model_field_names()
    kinds = "a ResponseParams field"
    if capture:
        names |= capture_names
        kinds = "a ResponseParams or MocapParams field"
    out = []
    for item in items:
        if "=" not in item:
            raise ValueError(f"{flag} must be PARAM=V1,V2,..., got {item!r}")
        name, values = item.split("=", 1)
        if name not in names:
            raise ValueError(f"{flag} parameter must be {kinds}, got {name!r}")
        try:
            numbers = [float(v) for v in values.split(",") if v]
        except ValueError as err:
            raise ValueError(f"{flag} values must be numbers, got {values!r}") from err
        if not numbers or not all(math.isfinite(v) for v in numbers):
            raise ValueError(f"{flag} {name} needs one or more finite values (PARAM=V1,V2,...), got {values!r}")
        out.append((name, numbers))
    return out


def add_set(parser: argparse.ArgumentParser) -> None:
    """``--set PARAM=V`` (repeatable): model parameters changed from the profile's for the run."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="PARAM=V",
        help="change a model parameter (a ResponseParams field, or a MocapParams one for the capture) from the "
        "profile's value for this run (repeat to change several together; the report names them)",
    )


def parse_set(items: list[str], profile: str) -> dict[str, float]:
    """``--set PARAM=V`` items as overrides (one value each, a parameter once), checked against
    ``profile``'s model before anything runs: an error names the items and the allowed range."""
    from beetle_sim.profiles import model_params

    out = {}
    for name, values in parse_vary(items, "--set"):
        if len(values) != 1 or name in out:
            raise ValueError(f"--set takes one value per parameter, once each: got {name}={values} (use --vary)")
        out[name] = values[0]
    try:
        model_params(profile, out)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{' '.join(f'--set {item}' for item in items)}: {err}") from None
    return out
