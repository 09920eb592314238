"""The committed MJCF exports in ``assets/``: where they are, how they are regenerated, loading.

``assets/beetle.xml`` and ``assets/scene.xml`` are exports of ``beetle_sim.body`` at the default
anatomy, kept in the repository so a change to the body shows in a diff. ``beetle-sim
build-assets`` rewrites them; ``tests/test_body.py`` fails when they drift from the builder.
"""

from __future__ import annotations

import functools
import hashlib
from importlib.resources import files
from pathlib import Path

import mujoco

from beetle_sim.body import build_beetle_spec, build_scene_spec

MODEL_FILES = {"beetle.xml": build_beetle_spec, "scene.xml": build_scene_spec}
FIT_FILES = ("response_fit.json", "response_fit_captured.json")
"""The response fits a profile can build on, in the order of ``fit.MEASURES`` (``beetle-sim fit
--measure true`` and ``captured``)."""
SIMULATION_FILES = ("beetle.xml", "scene.xml", "drive_map.json", *FIT_FILES)
"""The assets every simulation loads (the body, its drive map and the response fits). A run's
digest takes these and its own profile's values; the paper's tables and the calibration targets
are read by the analysis, not the simulation, and a policy enters by its file's hash."""


SOURCE_PACKAGES = ("beetle_sim", "beetle_sim.envs", "beetle_sim.controllers", "beetle_sim.experiments")
"""beetle-sim's Python packages, each one flat folder (``pyproject.toml``'s package-dir)."""


def assets_dir() -> Path:
    """The installed ``beetle_sim.assets`` folder (the repository's ``assets/`` when editable)."""
    return Path(str(files("beetle_sim.assets")))


def files_sha256(root: Path, names) -> str:
    """SHA-256 over files under ``root``, each as its relative name and its bytes, in order."""
    digest = hashlib.sha256()
    for name in names:
        digest.update(str(name).encode() + b"\0" + (root / name).read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def source_sha256() -> str:
    """SHA-256 over beetle-sim's Python source, each file as ``package/name.py`` and its bytes (the
    same code hashes alike, installed or editable). The version string does not change with the
    code, so this is what tells a run, a bank row or a Ray worker under other code from one under
    this code."""
    digest = hashlib.sha256()
    for package in SOURCE_PACKAGES:
        for path in sorted(Path(str(files(package))).glob("*.py")):
            digest.update(f"{package}/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def simulation_files_sha256() -> str:
    """SHA-256 of ``SIMULATION_FILES``."""
    return files_sha256(assets_dir(), SIMULATION_FILES)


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
