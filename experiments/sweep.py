"""Running the replication sweep: the beetles batched, written as it goes, resumable.

The pending beetles run on an ``Executor`` (``beetle_sim.executor``): with one worker all of
them in one ``TrialBatch`` here (one slot per beetle); on Ray one chunk of about equal work per
node, its ``TrialBatch`` stepping the bodies on the node's cores. Each finished trial streams
back to this process, the driver, which appends it at once (flushed and fsynced) as one JSON
line to its beetle's record file ``DIR/records/beetle_NNN.jsonl``; workers never write the
folder. A beetle's trials run in order, because attenuation carries over; every record holds the
session state after its trial, so a rerun restores it and continues with the next trial, never
redoing or losing one; a chunk rerun after its node died resends records already written, and
they are skipped. A truncated last line (a kill mid-write) is dropped and its trial rerun; any
other damage (a bad line, a duplicated or misplaced record, one of another configuration) is
refused with the file and line. A lock on ``DIR`` is held while a sweep runs, so two sweeps never
write one folder; ``DIR/sweep.json`` holds the configuration and version, and a rerun with other
arguments refuses it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

from tqdm import tqdm

from beetle_sim import jsonio
from beetle_sim.executor import Executor
from beetle_sim.experiments.protocol import SweepConfig, TrialBatch, design

MAX_SLOTS = 64
"""Beetles stepped together at most (more wait for a free slot)."""


def record_file(out: Path, beetle: int) -> Path:
    return out / "records" / f"beetle_{beetle:03d}.jsonl"


def read_records(path: Path, beetle: int | None = None, digest: str | None = None) -> list[dict]:
    """The complete records of one beetle's file, in trial order.

    A last line without its newline is a write cut short (a kill): it is dropped and its trial
    runs again. Anything else wrong is refused with the file and line: a line that is not a JSON
    record, a record of another beetle or out of order (a duplicated or pasted line), or with
    ``digest`` given, one written under another configuration or version.
    """
    if not path.is_file():
        return []
    text = path.read_text()
    lines = text.split("\n")
    complete = lines[:-1]  # the last piece has no newline after it: empty, or cut short
    records = []
    for number, line in enumerate(complete, start=1):
        where = f"{path}:{number}"
        try:
            record = json.loads(line)
            b, trial = record["beetle"], record["trial"]
        except (json.JSONDecodeError, KeyError, TypeError) as err:
            raise ValueError(f"{where}: not a trial record ({err}); the file is corrupt: repair or remove it") from None
        expected = (path_beetle(path) if beetle is None else beetle, len(records))
        if (b, trial) != expected:
            raise ValueError(
                f"{where}: a record of beetle {b} trial {trial} where beetle {expected[0]} trial {expected[1]} "
                "belongs (a duplicated or misplaced line): remove it, or choose another --out"
            )
        if digest is not None and record.get("config_digest") != digest:
            raise ValueError(
                f"{where}: written by another configuration, version, profile or set of model files "
                f"(digest {record.get('config_digest')}, this sweep {digest}): rerun with the arguments of that "
                "sweep, or choose another --out"
            )
        records.append(record)
    return records


def path_beetle(path: Path) -> int:
    """The beetle a record file belongs to, from its name (``beetle_NNN.jsonl``)."""
    try:
        return int(path.stem.split("_")[-1])
    except ValueError:
        raise ValueError(f"{path}: not a beetle record file (beetle_NNN.jsonl)") from None


def _repair(path: Path, records: list[dict]) -> None:
    """Rewrite a file that ends in a partial line, keeping its complete records."""
    text = "".join(jsonio.dumps(r) + "\n" for r in records)
    if path.is_file() and path.read_text() != text:
        path.write_text(text)


def _meta(config: SweepConfig) -> dict:
    from beetle_sim import __version__

    return {"config": config.to_dict(), "version": __version__, "digest": config.digest()}


def read_meta(out: Path) -> dict:
    """``out``'s ``sweep.json``: the configuration, version and digest it was begun with."""
    meta_path = out / "sweep.json"
    try:
        meta = json.loads(meta_path.read_text())
        if not isinstance(meta, dict) or "config" not in meta or "digest" not in meta:
            raise KeyError("a config and a digest")
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{meta_path}: not a sweep's metadata ({err}); remove it or choose another --out") from None
    return meta


def check_folder(config: SweepConfig, out: Path) -> None:
    """Refuse ``out`` if its ``sweep.json`` belongs to another configuration (or is unreadable)."""
    if not (out / "sweep.json").is_file():
        return
    existing = read_meta(out)
    if existing["digest"] != config.digest():
        raise ValueError(
            f"{out} holds a sweep with other arguments or version ({existing.get('config')}, "
            f"version {existing.get('version')}); rerun with those, or choose another --out"
        )


def prepare(config: SweepConfig, out: Path) -> None:
    """Create ``out`` for this configuration, or check that it already holds the same one. The
    metadata appears whole or not at all (written aside, then linked into place)."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "records").mkdir(exist_ok=True)
    check_folder(config, out)
    meta_path = out / "sweep.json"
    if not meta_path.is_file():
        aside = out / f".sweep.json.{os.getpid()}"
        aside.write_text(jsonio.dumps(_meta(config), indent=1) + "\n")
        try:
            os.link(aside, meta_path)  # fails if another process made it first
        except FileExistsError:
            check_folder(config, out)
        finally:
            aside.unlink()


@contextlib.contextmanager
def exclusive(out: Path, what: str = "sweep"):
    """Hold a lock on the folder itself (``flock`` on its descriptor) for the job: a second one
    into the same folder is refused, and no lock file is left behind."""
    fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"another {what} is running into {out} (it holds a lock on the folder)") from None
        yield
    finally:
        os.close(fd)  # releases the lock


def run_sweep(config: SweepConfig, out: Path, executor: Executor | None = None, progress=None) -> list[dict]:
    """Run (or resume) the sweep into ``out`` on ``executor`` (default: here, one process);
    return every record, beetle by beetle.

    Everything is checked before anything is written: the folder's metadata, every record (see
    ``read_records``), and the configuration itself (the batch is built: controller, policy,
    response parameters), so a refused run leaves the folder as it was."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"--out {out} cannot be created ({err.strerror})") from None
    if not os.access(out, os.W_OK):
        raise ValueError(f"--out {out} is not writable")
    try:
        return _run_sweep(config, out, executor or Executor(), progress)
    except BaseException:
        if created and not (out / "sweep.json").exists():  # refused before it began: leave nothing
            shutil.rmtree(out, ignore_errors=True)
        raise


def run_chunk(unit: tuple[SweepConfig, list, int]) -> Iterator[dict]:
    """One executor unit: a chunk of beetles' remaining trials in one ``TrialBatch`` whose bodies
    step on ``threads`` cores, each record yielded as its trial ends."""
    config, chunk, threads = unit
    batch = TrialBatch(config, slots=min(len(chunk), MAX_SLOTS), threads=threads)
    try:
        yield from batch.records(chunk)
    finally:
        batch.close()


def split(work: list, parts: int) -> list[list]:
    """``work`` (one item per beetle) in at most ``parts`` chunks of about equal trial counts,
    each keeping its beetles in order (largest first, each to the lightest chunk)."""
    chunks: list[list] = [[] for _ in range(min(parts, len(work)))]
    loads = [0] * len(chunks)
    for item in sorted(work, key=lambda item: -len(item[0])):
        lightest = loads.index(min(loads))
        chunks[lightest].append(item)
        loads[lightest] += len(item[0])
    return [sorted(c, key=lambda item: item[0][0].beetle) for c in chunks]


def _run_sweep(config: SweepConfig, out: Path, executor: Executor, progress) -> list[dict]:
    with exclusive(out):
        check_folder(config, out)
        work, finished, repairs = [], set(), []
        specs = design(config)
        for b in range(config.beetles):
            path = record_file(out, b)
            done = read_records(path, b, config.digest())
            if len(done) > config.trials:
                raise ValueError(f"{path}: {len(done)} records, more than --trials {config.trials}")
            repairs.append((path, done))
            finished.update((b, r["trial"]) for r in done)
            todo = [s for s in specs if s.beetle == b][len(done) :]
            if todo:
                work.append((todo, done[-1]["session_after"] if done else None))
        if work:  # the configuration and the workers are checked here, before any file is written
            TrialBatch(config, slots=1).close()
            executor.start()
        prepare(config, out)
        for path, done in repairs:
            _repair(path, done)
        if progress is not None:
            progress(len(finished))
        if not work:
            return load_all(config, out)
        # One chunk per node, its bodies stepped on the node's cores by threads, this batch's
        # observe/decide work overlapping the physics (measured on 2 cores: two single-core chunks
        # of a 19 x 3 sweep 23.6 and 20.5 s, the whole batch on two threads 21.6 s).
        nodes = executor.nodes()
        cpus = min(nodes)  # a node of 8 CPUs beside nodes of 2 takes four chunks of 2
        chunks = split(work, sum(n // cpus for n in nodes))
        units = [(config, chunk, cpus) for chunk in chunks]
        with contextlib.ExitStack() as stack:
            files = {}
            for _, record in executor.stream(run_chunk, units, cpus=cpus):
                key = (record["beetle"], record["trial"])
                if key in finished:  # a chunk rerun after its node died repeats what it had sent
                    continue
                b = record["beetle"]
                if b not in files:
                    files[b] = stack.enter_context(record_file(out, b).open("a"))
                jsonio.append_line(files[b], record)
                finished.add(key)
                if progress is not None:
                    progress(1)
    return load_all(config, out)


def load_all(config: SweepConfig, out: Path) -> list[dict]:
    records = []
    for b in range(config.beetles):
        records.extend(read_records(record_file(out, b), b)[: config.trials])
    return records


def load_finished(folder: Path) -> tuple[SweepConfig, str, list[dict]]:
    """A finished sweep's (or evaluation's) configuration, the digest its records carry and its
    records, in beetle and trial order; a clear error for a folder that is not one, an unfinished
    one, or a record of another configuration in it (``read_records``)."""
    from dataclasses import fields

    if not (folder / "sweep.json").is_file():
        raise ValueError(f"{folder} is not a sweep or evaluate output folder (no sweep.json)")
    meta = read_meta(folder)
    given = {"decision_clock": "fixed", **meta["config"]}  # folders from before the option ran on the fixed clock
    unknown = sorted(set(given) - {f.name for f in fields(SweepConfig)})
    if unknown:
        raise ValueError(f"{folder / 'sweep.json'}: configuration fields {unknown} are not this version's")
    config = SweepConfig(**given)
    records = []
    for b in range(config.beetles):
        records += read_records(record_file(folder, b), b, meta["digest"])[: config.trials]
    total = config.beetles * config.trials
    if len(records) < total:
        raise ValueError(
            f"{folder} is unfinished ({len(records)} of {total} trials): finish it with the command that began it "
            "(the arguments in its sweep.json)"
        )
    return config, meta["digest"], records


def one_sweep(config: SweepConfig, out: Path, executor: Executor) -> tuple[list[dict], dict]:
    total = config.beetles * config.trials
    before = {(r["beetle"], r["trial"]) for r in load_all(config, out)} if (out / "sweep.json").is_file() else set()
    started = time.perf_counter()
    with tqdm(total=total, desc=f"sweep {out.name}", unit="trial", disable=None) as bar:
        records = run_sweep(config, out, executor, progress=bar.update)
    wall = time.perf_counter() - started
    ran = [r for r in records if (r["beetle"], r["trial"]) not in before]
    simulated_now = sum(r["navigation_time_s"] for r in ran)
    return records, {
        "trials": len(records),
        "trials_run": len(ran),
        "wall_s": wall,
        "simulated_s": sum(r["navigation_time_s"] for r in records),
        "workers": executor.workers,
        "ray_address": executor.address,
        "simulated_per_wall_s": simulated_now / max(wall, 1e-9),
    }


__all__ = ["SweepConfig", "load_all", "load_finished", "one_sweep", "prepare", "read_records", "run_sweep"]
