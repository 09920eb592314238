"""Named beetle models: which response parameters a beetle is built with, and what data they saw.

- ``s1``: the response model fitted to Table S1 and the response figures (``beetle-sim fit``),
  with the issue-12 mechanisms off: a beetle that walks steadily and always answers.
- ``prior``: ``s1`` plus the stop-and-go, immobility and failing-response mechanisms at the
  medians of their literature brackets (``assets/profiles/prior.json``, a source per value). Of
  Table S2 only one relation went into it (speed grows with stimuli per second, behind
  ``rest_activity``'s bracket; declared in its ``saw``), so its sweep predicts the table's cells.
- ``calibrated``: the posterior point estimate of the behaviour calibration
  (``assets/profiles/calibrated.json``, written by that calibration with the data it saw).

Every report names the profile that ran and what it saw (``Profile.describe``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields

from beetle_sim.model_files import assets_dir

PROFILES = ("s1", "prior", "calibrated")
DEFAULT_PROFILE = "s1"
"""The default until the calibrated profile exists (issue 12)."""
S1_SAW = ("Table S1", "Fig. 1D (rise)", "Fig. 1F (elytra gain)")


@dataclass(frozen=True)
class Profile:
    name: str
    overrides: dict
    """ResponseParams values on top of the fit."""
    saw: tuple[str, ...]
    """The data the profile's numbers were fitted to."""

    def describe(self) -> str:
        return f"profile `{self.name}` (saw: {', '.join(self.saw)})"


def load_profile(name: str = DEFAULT_PROFILE) -> Profile:
    """The profile ``name`` (one of ``PROFILES``), read from ``assets/profiles/``."""
    from beetle_sim.response import ResponseParams

    if name not in PROFILES:
        raise ValueError(f"--profile must be one of {', '.join(PROFILES)}, got {name!r}")
    if name == "s1":
        return Profile("s1", {}, S1_SAW)
    path = assets_dir() / "profiles" / f"{name}.json"
    if not path.is_file():
        hint = " (written by the behaviour calibration, not built yet)" if name == "calibrated" else ""
        raise FileNotFoundError(f"profile {name!r}: {str(path)!r} not found{hint}")
    try:
        data = json.loads(path.read_text())
        overrides = {key: float(entry["value"]) for key, entry in data["params"].items()}
        saw = tuple(str(s) for s in data["saw"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, AttributeError) as err:
        raise ValueError(f"{str(path)!r} is not a beetle-sim profile (params.*.value, saw): {err!r}") from err
    known = {f.name for f in fields(ResponseParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"{str(path)!r}: unknown ResponseParams fields {unknown}")
    return Profile(name, overrides, saw)
