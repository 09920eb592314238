"""JSON that every parser reads: NaN and infinities are written as ``null``, never as the bare
``NaN``/``Infinity`` Python's ``json`` emits by default (not JSON); numpy scalars and arrays
are written as numbers and lists."""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np


def plain(value: Any) -> Any:
    """``value`` with non-finite floats as None and numpy types as Python ones, recursively."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def dumps(value: Any, **kwargs) -> str:
    """``json.dumps`` of ``plain(value)``, refusing anything still not JSON (other types: ``str``)."""
    kwargs.setdefault("default", str)
    return json.dumps(plain(value), allow_nan=False, **kwargs)


def append_line(f, value: Any) -> None:
    """``value`` appended to the open file ``f`` as one JSON line, flushed and fsynced: a
    process killed after this returns loses nothing it wrote (the sweep's records, the
    calibration's bank)."""
    f.write(dumps(value) + "\n")
    f.flush()
    os.fsync(f.fileno())
