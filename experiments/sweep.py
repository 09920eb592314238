"""Running the replication sweep: parallel, written as it goes, resumable.

Each finished trial is appended at once (flushed and fsynced) as one JSON line to its beetle's
record file ``DIR/records/beetle_NNN.jsonl``; workers never share a file. A beetle's trials run in
order in one worker, because attenuation carries over; every record holds the session state after
its trial, so a rerun restores it and continues with the next trial, never redoing or losing one.
A truncated last line (a kill mid-write) is dropped and its trial rerun. A worker locks its
beetle's file while it runs, so a straggler of a killed sweep and its resumption never both write.
``DIR/sweep.json`` holds the configuration and version; a rerun with other arguments refuses it.
"""

from __future__ import annotations

import fcntl
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from queue import Empty

from beetle_sim.experiments.protocol import SweepConfig, TrialRunner, design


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


def _run_beetle(args) -> int:
    """Worker: run one beetle's remaining trials, appending each record as it finishes.

    The worker holds an exclusive lock on the beetle's record file while it runs, so a resumed
    sweep waits for a straggler of an interrupted one (a worker whose parent was killed) and then
    reads its complete records; a worker whose parent is gone stops before its next trial.
    """
    config, beetle, out, queue = args
    parent = os.getppid()
    path = record_file(out, beetle)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a+") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = read_records(path)
        _repair(path, done)
        specs = [s for s in design(config) if s.beetle == beetle][len(done) :]
        if not specs:
            return 0
        runner = TrialRunner(config)
        session = done[-1]["session_after"] if done else None
        ran = 0
        with path.open("a") as f:
            for spec in specs:
                if os.getppid() != parent:  # orphaned: the sweep that started us is gone
                    break
                record = runner.run(spec, session)
                f.write(json.dumps(record) + "\n")
                f.flush()
                os.fsync(f.fileno())
                session = record["session_after"]
                ran += 1
                if queue is not None:
                    queue.put(1)
        return ran


def run_sweep(config: SweepConfig, out: Path, workers: int = 2, progress=None) -> list[dict]:
    """Run (or resume) the sweep into ``out``; return every record, beetle by beetle."""
    prepare(config, out)
    pending = [b for b in range(config.beetles) if len(read_records(record_file(out, b))) < config.trials]
    finished = config.beetles * config.trials - sum(
        config.trials - len(read_records(record_file(out, b))) for b in pending
    )
    if progress is not None:
        progress(finished)
    if pending and workers <= 1:
        for b in pending:
            _run_beetle_with_progress(config, b, out, progress)
    elif pending:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        with context.Manager() as manager:
            queue = manager.Queue()
            with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
                futures = [pool.submit(_run_beetle, (config, b, out, queue)) for b in pending]
                while True:  # tick per finished trial; stop when every worker is done
                    try:
                        queue.get(timeout=0.5)
                    except Empty:
                        if all(f.done() for f in futures):
                            break
                        continue
                    if progress is not None:
                        progress(1)
                for future in futures:
                    future.result()  # re-raise a worker's error here
    return load_all(config, out)


def _run_beetle_with_progress(config, beetle, out, progress) -> None:
    class _Ticks:
        def put(self, n):
            if progress is not None:
                progress(n)

    _run_beetle((config, beetle, out, _Ticks()))


def load_all(config: SweepConfig, out: Path) -> list[dict]:
    records = []
    for b in range(config.beetles):
        records.extend(read_records(record_file(out, b))[: config.trials])
    return records


__all__ = ["SweepConfig", "load_all", "prepare", "read_records", "run_sweep"]
