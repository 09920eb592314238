"""One import namespace, ``beetle_sim``, in editable and in wheel installs."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCE_DIRS = ("beetle_sim", "envs", "controllers", "experiments", "assets")
PROBE = (
    "import beetle_sim, beetle_sim.envs, beetle_sim.controllers, beetle_sim.experiments\n"
    "from beetle_sim.model_files import assets_dir\n"
    "print(beetle_sim.__file__); print(beetle_sim.envs.__file__); print(assets_dir())\n"
    "assert (assets_dir() / 'scene.xml').is_file()\n"
)


def _probe(cwd: Path, extra_path: Path | None = None) -> list[str]:
    code = PROBE if extra_path is None else f"import sys; sys.path.insert(0, {str(extra_path)!r})\n" + PROBE
    done = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, check=True)
    return done.stdout.split()


def test_editable_install_maps_folders_into_the_namespace(tmp_path):
    package, envs, assets = _probe(cwd=tmp_path)
    assert Path(package) == REPO / "beetle_sim" / "__init__.py"
    assert Path(envs) == REPO / "envs" / "__init__.py"
    assert Path(assets) == REPO / "assets"


def test_wheel_install_has_one_namespace_and_its_assets(tmp_path):
    # Build from a copy: setuptools writes build/ beside the sources.
    source = tmp_path / "source"
    for name in SOURCE_DIRS:
        shutil.copytree(REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, source / name)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(REPO),
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("beetle_sim-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert tops == {"beetle_sim"}, f"wheel puts {tops} in site-packages"
    assert "beetle_sim/envs/__init__.py" in names
    assert "beetle_sim/assets/scene.xml" in names
    assert "beetle_sim/assets/policies/ppo_sine_path.zip" in names  # evaluate works out of the box
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-compile",
            "--target",
            str(site),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    package, envs, assets = _probe(cwd=tmp_path, extra_path=site)
    assert Path(package) == site / "beetle_sim" / "__init__.py"
    assert Path(envs) == site / "beetle_sim" / "envs" / "__init__.py"
    assert Path(assets) == site / "beetle_sim" / "assets"
