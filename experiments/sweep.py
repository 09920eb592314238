"""Running the replication sweep: the beetles batched, written as it goes, resumable.

The pending beetles run together in one ``TrialBatch`` (one slot per beetle, their bodies
stepped together on ``--workers`` cores on the physics backend). Each finished trial is appended
at once (flushed and fsynced) as one JSON line to its beetle's record file
``DIR/records/beetle_NNN.jsonl``; only this process writes them. A beetle's trials run in order,
because attenuation carries over; every record holds the session state after its trial, so a
rerun restores it and continues with the next trial, never redoing or losing one. A truncated
last line (a kill mid-write) is dropped and its trial rerun. ``DIR/sweep.lock`` is held while a
sweep runs, so two sweeps never write one folder; ``DIR/sweep.json`` holds the configuration and
version, and a rerun with other arguments refuses it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import time
from pathlib import Path

from tqdm import tqdm

from beetle_sim.experiments.protocol import SweepConfig, TrialBatch, design

MAX_SLOTS = 64
"""Beetles stepped together at most (more wait for a free slot)."""


def record_file(out: Path, beetle: int) -> Path:
    return out / "records" / f"beetle_{beetle:03d}.jsonl"


def read_records(path: Path) -> list[dict]:
    """Complete records of one file, in order; a partial last line is ignored."""
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return records


def _repair(path: Path, records: list[dict]) -> None:
    """Rewrite a file that ends in a partial line, keeping its complete records."""
    text = "".join(json.dumps(r) + "\n" for r in records)
    if path.is_file() and path.read_text() != text:
        path.write_text(text)


def prepare(config: SweepConfig, out: Path) -> None:
    """Create ``out`` for this configuration, or check that it already holds the same one."""
    from beetle_sim import __version__

    out.mkdir(parents=True, exist_ok=True)
    (out / "records").mkdir(exist_ok=True)
    meta = {"config": config.to_dict(), "version": __version__, "digest": config.digest()}
    meta_path = out / "sweep.json"
    if meta_path.is_file():
        existing = json.loads(meta_path.read_text())
        if existing.get("digest") != meta["digest"]:
            raise ValueError(
                f"{out} holds a sweep with other arguments or version ({existing.get('config')}, "
                f"version {existing.get('version')}); rerun with those, or choose another --out"
            )
    else:
        meta_path.write_text(json.dumps(meta, indent=1) + "\n")


@contextlib.contextmanager
def _exclusive(out: Path):
    """Hold ``out/sweep.lock`` for the sweep; a second sweep into the same folder is refused."""
    with (out / "sweep.lock").open("a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"another sweep is running into {out} (it holds {out / 'sweep.lock'})") from None
        yield


def run_sweep(config: SweepConfig, out: Path, workers: int = 2, progress=None) -> list[dict]:
    """Run (or resume) the sweep into ``out``; return every record, beetle by beetle."""
    out.mkdir(parents=True, exist_ok=True)
    with _exclusive(out):
        prepare(config, out)
        work, files, finished = [], {}, 0
        specs = design(config)
        for b in range(config.beetles):
            path = record_file(out, b)
            done = read_records(path)[: config.trials]
            _repair(path, done)
            finished += len(done)
            todo = [s for s in specs if s.beetle == b][len(done) :]
            if todo:
                work.append((todo, done[-1]["session_after"] if done else None))
        if progress is not None:
            progress(finished)
        if work:
            batch = TrialBatch(config, slots=min(len(work), MAX_SLOTS), threads=workers)
            try:
                with contextlib.ExitStack() as stack:

                    def write(record: dict) -> None:
                        b = record["beetle"]
                        if b not in files:
                            files[b] = stack.enter_context(record_file(out, b).open("a"))
                        f = files[b]
                        f.write(json.dumps(record) + "\n")
                        f.flush()
                        os.fsync(f.fileno())
                        if progress is not None:
                            progress(1)

                    batch.run(work, write)
            finally:
                batch.close()
    return load_all(config, out)


def load_all(config: SweepConfig, out: Path) -> list[dict]:
    records = []
    for b in range(config.beetles):
        records.extend(read_records(record_file(out, b))[: config.trials])
    return records


def one_sweep(config: SweepConfig, out: Path, workers: int) -> tuple[list[dict], dict]:
    total = config.beetles * config.trials
    before = {(r["beetle"], r["trial"]) for r in load_all(config, out)} if (out / "sweep.json").is_file() else set()
    started = time.perf_counter()
    with tqdm(total=total, desc=f"sweep {out.name}", unit="trial", disable=None) as bar:
        records = run_sweep(config, out, workers=workers, progress=bar.update)
    wall = time.perf_counter() - started
    ran = [r for r in records if (r["beetle"], r["trial"]) not in before]
    simulated_now = sum(r["navigation_time_s"] for r in ran)
    return records, {
        "trials": len(records),
        "trials_run": len(ran),
        "wall_s": wall,
        "simulated_s": sum(r["navigation_time_s"] for r in records),
        "workers": workers,
        "simulated_per_wall_s": simulated_now / max(wall, 1e-9),
    }


__all__ = ["SweepConfig", "load_all", "one_sweep", "prepare", "read_records", "run_sweep"]
