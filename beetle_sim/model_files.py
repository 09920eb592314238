"""The committed MJCF exports in ``assets/``: where they are, how they are regenerated, loading.

``assets/beetle.xml`` and ``assets/scene.xml`` are exports of ``beetle_sim.body`` at the default
anatomy, kept in the repository so a change to the body shows in a diff. ``beetle-sim
build-assets`` rewrites them; ``tests/test_body.py`` fails when they drift from the builder.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import mujoco

from beetle_sim.body import build_beetle_spec, build_scene_spec

MODEL_FILES = {"beetle.xml": build_beetle_spec, "scene.xml": build_scene_spec}


def assets_dir() -> Path:
    """The installed ``beetle_sim.assets`` folder (the repository's ``assets/`` when editable)."""
    return Path(str(files("beetle_sim.assets")))


def export_xml() -> dict[str, str]:
    """MJCF text of every committed model file, from the builder at default parameters."""
    return {name: build().to_xml() for name, build in MODEL_FILES.items()}


def write_assets(out_dir: Path | None = None) -> list[Path]:
    """Write the exports to ``out_dir`` (default: the assets folder); return the paths."""
    out_dir = Path(out_dir) if out_dir is not None else assets_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in export_xml().items():
        path = out_dir / name
        path.write_text(text)
        written.append(path)
    return written


def load_model(path: str | Path) -> mujoco.MjModel:
    """Load an MJCF file with a clear error when it is missing or not a valid model."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file {str(path)!r} does not exist (regenerate: beetle-sim build-assets)")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise ValueError(f"model file {str(path)!r} is not a valid MJCF model: {err}") from err
