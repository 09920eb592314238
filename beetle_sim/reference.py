"""The paper's tables, from the project's own copies in ``assets/`` (never from shared/)."""

from __future__ import annotations

import csv
from pathlib import Path

from beetle_sim.model_files import assets_dir

TABLE_S1_STIMULI = 859
"""Table S1 pools n = 859 stimuli from N = 16 beetles; per-bin counts are not given."""


def _data_lines(path: Path) -> list[str]:
    if not path.is_file():
        raise FileNotFoundError(f"reference table {str(path)!r} not found")
    return [line for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]


def load_table_s1(path: str | Path | None = None) -> list[dict]:
    """Table S1 as rows ``{side, freq_low_hz, freq_high_hz, mean_deg, sd_deg}``; side = antenna."""
    path = Path(path) if path is not None else assets_dir() / "table_s1_turning.csv"
    rows = []
    try:
        for rec in csv.DictReader(_data_lines(path)):
            for side in ("left", "right"):
                rows.append(
                    {
                        "side": side,
                        "freq_low_hz": int(rec["freq_low_hz"]),
                        "freq_high_hz": int(rec["freq_high_hz"]),
                        "mean_deg": float(rec[f"{side}_antenna_mean_deg"]),
                        "sd_deg": float(rec[f"{side}_antenna_sd_deg"]),
                    }
                )
    except (KeyError, ValueError, TypeError) as err:
        raise ValueError(f"{str(path)!r} is not Table S1 (columns or values off): {err}") from err
    if len(rows) != 8:
        raise ValueError(f"{str(path)!r} must hold 4 frequency bins, got {len(rows) // 2}")
    return sorted(rows, key=lambda r: (r["side"], r["freq_low_hz"]))
