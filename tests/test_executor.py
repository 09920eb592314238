"""The executor: the same items here and on Ray, a unit's error reaching the driver as itself,
and a fingerprint that changes with any model file."""

import math
import shutil
from importlib.resources import files
from pathlib import Path

import pytest

from beetle_sim import executor as executor_module
from beetle_sim.executor import Executor
from beetle_sim.model_files import assets_dir


@pytest.mark.parametrize("workers", [1, 2], ids=["here", "ray"])
def test_units_give_their_items_and_their_errors_as_raised(workers):
    with Executor(workers) as ex:
        assert ex.local == (workers == 1)
        assert sorted(ex.stream(math.sqrt, [9.0, 4.0])) == [(0, 3.0), (1, 2.0)]
        with pytest.raises(ValueError, match="math domain error"):  # not wrapped in a Ray error
            list(ex.stream(math.sqrt, [4.0, -1.0]))


def test_a_released_executor_stops_ray_in_the_background_and_takes_no_more_work():
    import ray

    with Executor(2) as ex:
        assert list(ex.stream(math.sqrt, [16.0])) == [(0, 4.0)]
        ex.release()
        with pytest.raises(RuntimeError, match="this executor was released"):
            list(ex.stream(math.sqrt, [1.0]))
    assert not ray.is_initialized()


def test_bad_workers_are_refused_by_name():
    with pytest.raises(ValueError, match="--workers must be a positive integer, got 0"):
        Executor(0)


def test_the_fingerprint_covers_every_model_file(tmp_path, monkeypatch):
    copy = tmp_path / "assets"
    shutil.copytree(assets_dir(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr("beetle_sim.model_files.assets_dir", lambda: copy)
    compute = executor_module.fingerprint.__wrapped__  # uncached
    base = compute()
    assert base == compute()  # the same files, the same print
    fit = copy / "response_fit.json"
    fit.write_bytes(fit.read_bytes() + b" ")
    edited = compute()
    assert edited["assets_sha256"] != base["assets_sha256"] and edited["version"] == base["version"]
    (copy / "policies" / "ppo_sine_path.zip").rename(copy / "policies" / "renamed.zip")
    assert compute()["assets_sha256"] != edited["assets_sha256"]


def test_the_fingerprint_and_a_runs_digest_cover_the_source(tmp_path, monkeypatch):
    """A comment added to one source file changes the source hash, the worker fingerprint and a
    sweep's digest (so no run resumes, and no worker serves, under other code)."""
    from beetle_sim import model_files
    from beetle_sim.experiments.protocol import SweepConfig

    copies = {}
    for package in model_files.SOURCE_PACKAGES:
        copies[package] = tmp_path / package
        shutil.copytree(Path(str(files(package))), copies[package], ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(model_files, "files", lambda package: copies.get(package) or files(package))
    compute = model_files.source_sha256.__wrapped__  # uncached
    base = compute()
    assert base == compute()
    config, fingerprint = SweepConfig(), executor_module.fingerprint.__wrapped__
    digest, print_ = config.digest(), fingerprint()
    target = copies["beetle_sim.envs"] / "task.py"
    target.write_text(target.read_text() + "# edited\n")
    edited = compute()
    assert edited != base
    monkeypatch.setattr(model_files, "source_sha256", lambda: edited)
    monkeypatch.setattr("beetle_sim.experiments.protocol.source_sha256", lambda: edited)
    assert config.digest() != digest
    assert fingerprint()["source_sha256"] == edited != print_["source_sha256"]


def _worker_pid(seconds: float) -> int:
    """A unit: this worker's pid, after ``seconds`` of work."""
    import os
    import time

    time.sleep(seconds)
    return os.getpid()


def test_the_embedded_workers_serve_every_unit_of_a_command_without_restarting():
    """Batches of units one after another, as the bench and a --vary sweep run them (one unit on
    both CPUs, then two on one each): every unit runs in a worker already started, not in a new
    process that imports beetle-sim and MuJoCo again (~3 s). With Ray's default, the worker left
    idle while a unit holds both CPUs is ended after 1 s and the next batch starts a new one."""
    with Executor(2) as ex:
        started = {pid for _, pid in ex.stream(_worker_pid, [0.5, 0.5])}
        for _ in range(2):
            list(ex.stream(_worker_pid, [1.5], cpus=2))
            assert {pid for _, pid in ex.stream(_worker_pid, [0.5, 0.5])} == started
    assert len(started) == 2
