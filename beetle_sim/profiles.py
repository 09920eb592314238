"""Named beetle models: which response parameters a beetle is built with, and what data they saw.

A profile's values are ``ResponseParams`` fields (the beetle) or ``MocapParams`` fields (how its
motion capture failed: ``mislabel_fraction``); ``split_overrides`` sorts a flat dict of them, so a
sweep's ``--set``, a calibration draw and a profile name either kind the same way.

- ``s1``: the response model fitted to Table S1 and the response figures (``beetle-sim fit``,
  ``assets/response_fit.json``: the responses read from the body's true poses), with the issue-12
  mechanisms off: a beetle that walks steadily and always answers.
- ``prior``: ``s1``'s fit read through the motion capture, plus the stop-and-go, immobility and
  failing-response mechanisms at the medians of their literature brackets
  (``assets/profiles/prior.json``, a source per value). Of Table S2 only one relation went into
  it (speed grows with stimuli per second, behind ``rest_activity``'s and ``run_tau_s``'s
  brackets; declared in its ``saw``), so its sweep predicts the table's cells.
- ``calibrated``: the posterior point estimate of the behaviour calibration
  (``assets/profiles/calibrated.json``, written by that calibration with the data it saw).

A profile names the fit it is built on (its file's ``fit``, default ``response_fit.json``):
``prior`` and ``calibrated`` build on ``response_fit_captured.json``, the same fit with its
physics stage read through the motion capture's filtered trajectory, as the paper measured
Table S1 and Fig. 1F (2.5; ``beetle-sim fit --measure captured``).

Every report names the profile that ran and what it saw (``Profile.describe``).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

from beetle_sim.model_files import FIT_FILES, assets_dir

PROFILES = ("s1", "prior", "calibrated")
DEFAULT_PROFILE = "calibrated"
"""The beetle every builder makes unless told otherwise (issue 12: ``calibrated`` is the default)."""
S1_SAW = ("Table S1", "Fig. 1D (rise)", "Fig. 1F (elytra gain)")
DEFAULT_FIT = "response_fit.json"
"""The fit a profile builds on unless its file names another (``s1``'s)."""


@dataclass(frozen=True)
class Profile:
    name: str
    overrides: dict
    """ResponseParams values on top of the fit."""
    capture: dict
    """MocapParams values on top of its defaults."""
    saw: tuple[str, ...]
    """The data the profile's numbers were fitted to."""
    fit: str = DEFAULT_FIT
    """The fit file in ``assets/`` its response parameters start from."""

    def describe(self) -> str:
        return f"profile `{self.name}` on `{self.fit}` (saw: {', '.join(self.saw)})"


def _check_name(name: str) -> None:
    if name not in PROFILES:
        raise ValueError(f"--profile must be one of {', '.join(PROFILES)}, got {name!r}")


def load_profile(name: str = DEFAULT_PROFILE) -> Profile:
    """The profile ``name`` (one of ``PROFILES``), read from ``assets/profiles/``."""
    _check_name(name)
    if name == "s1":
        return Profile("s1", {}, {}, S1_SAW)
    path = assets_dir() / "profiles" / f"{name}.json"
    if not path.is_file():
        hint = " (written by the behaviour calibration, not built yet)" if name == "calibrated" else ""
        raise FileNotFoundError(f"profile {name!r}: {str(path)!r} not found{hint}")
    try:
        data = json.loads(path.read_text())
        values = {key: float(entry["value"]) for key, entry in data["params"].items()}
        saw = tuple(str(s) for s in data["saw"])
        fit = data.get("fit", DEFAULT_FIT)
        if fit not in FIT_FILES:
            raise ValueError(f"fit must be one of {', '.join(FIT_FILES)}, got {fit!r}")
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as err:
        raise ValueError(f"{str(path)!r} is not a beetle-sim profile (params.*.value, saw): {err!r}") from err
    try:
        overrides, capture = split_overrides(values)
    except ValueError as err:
        raise ValueError(f"{str(path)!r}: {err}") from None
    return Profile(name, overrides, capture, saw, fit)


def posterior_path(name: str) -> Path:
    """Where profile ``name``'s posterior draws live (only a calibration writes one)."""
    return assets_dir() / "profiles" / f"{name}_posterior.csv"


def posterior_draws(name: str, count: int) -> list[dict]:
    """The first ``count`` draws of profile ``name``'s posterior (``<name>_posterior.csv``, one
    column per calibrated parameter, one row per independent draw, as ``calibrate-behaviour``
    sampled them), each a dict of model parameters to set on top of the profile."""
    _check_name(name)
    path = posterior_path(name)
    if not path.is_file():
        raise FileNotFoundError(
            f"--posterior-draws: profile {name!r} has no posterior ({str(path)!r} not found); "
            "only a calibration writes one (beetle-sim calibrate-behaviour --install: the calibrated profile)"
        )
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            draws = [{key: float(value) for key, value in row.items()} for row in reader]
    except (csv.Error, TypeError, ValueError) as err:
        what = "a header of parameter names, rows of numbers"
        raise ValueError(f"{str(path)!r} is not a posterior file ({what}): {err!r}") from None
    if not draws or not all(math.isfinite(v) for d in draws for v in d.values()):
        raise ValueError(f"{str(path)!r} is not a posterior file: no rows, or a value that is not a finite number")
    if not 1 <= count <= len(draws):
        raise ValueError(f"--posterior-draws must be in [1, {len(draws)}] (the draws in {str(path)!r}), got {count}")
    try:
        split_overrides(draws[0])
    except ValueError as err:
        raise ValueError(f"{str(path)!r}: {err}") from None
    return draws[:count]


def model_field_names() -> tuple[set[str], set[str]]:
    """The names a model parameter can have: (ResponseParams fields, MocapParams fields)."""
    from beetle_sim.envs.mocap import MocapParams
    from beetle_sim.response import ResponseParams

    return {f.name for f in fields(ResponseParams)}, {f.name for f in fields(MocapParams)}


def split_overrides(values: dict) -> tuple[dict, dict]:
    """A flat dict of model parameters as (ResponseParams fields, MocapParams fields); a name
    that is neither is refused, naming both sets' fields."""
    response_names, capture_names = model_field_names()
    unknown = sorted(set(values) - response_names - capture_names)
    if unknown:
        raise ValueError(
            f"unknown model parameters {unknown}: neither ResponseParams nor MocapParams fields "
            f"(MocapParams: {', '.join(sorted(capture_names))})"
        )
    response = {k: v for k, v in values.items() if k in response_names}
    return response, {k: v for k, v in values.items() if k in capture_names}


def model_params(profile: str = DEFAULT_PROFILE, overrides: dict | None = None):
    """The (ResponseParams, MocapParams) a beetle and its capture are built with: the fit, the
    profile's values, then ``overrides`` (either kind's fields)."""
    from beetle_sim.envs.mocap import load_capture_params
    from beetle_sim.response import load_response_params

    response, capture = split_overrides(overrides or {})
    return load_response_params(profile=profile, **response), load_capture_params(profile, **capture)
