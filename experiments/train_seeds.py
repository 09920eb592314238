"""``beetle-sim train --seeds A..B``: one training run per seed, as units of the executor (Ray).

Seed S trains into ``OUT/seed_S/`` what ``beetle-sim train --seed S --out OUT/seed_S`` would: the
same files and, the training being deterministic per seed, the same policy
(``tests/test_train.py``). The runs go to ``beetle_sim.executor.Executor``: an embedded Ray
instance sized by ``--workers``, a cluster with ``--address``, this process with ``--workers 1``.

Workers never write ``OUT``. A unit trains in a temporary folder on its own node, laid out from
what the driver holds of that seed (its ``config.json``, the newest whole checkpoint, the logs),
and sends back every file that changed each time it saves a checkpoint, and once more when it
ends, with the names of those it removed. The driver writes each file whole (a partial name,
fsynced, renamed into place) and removes the removed ones. So a
cluster needs no shared filesystem, and a run interrupted anywhere (Ctrl-C, the driver killed, a
node lost) resumes, when the same command is given again, from the newest checkpoint that reached
the driver; what a unit learnt after it is trained again.
"""

from __future__ import annotations

import os
import queue
import statistics
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

from beetle_sim import jsonio
from beetle_sim.experiments.train import TrainConfig, latest_checkpoint, prepare

SUMMARY = "summary.json"
"""Written by the driver (it names the driver's model path), not streamed."""
MAX_SEEDS = 1000
"""The most seeds one ``--seeds`` range may hold."""


def parse_seeds(text: str) -> tuple[int, ...]:
    """``A..B`` (both included, A <= B) -> the seeds A, A + 1, ..., B."""
    from beetle_sim.experiments.options import SEED_MAX

    first, sep, last = text.partition("..")
    try:
        low, high = int(first), int(last)
    except ValueError:
        low = high = -1
    if not sep or not 0 <= low <= high <= SEED_MAX or high - low >= MAX_SEEDS:
        raise ValueError(
            f"must be A..B with 0 <= A <= B <= {SEED_MAX} and at most {MAX_SEEDS} seeds, e.g. 0..4; got {text!r}"
        )
    return tuple(range(low, high + 1))


def seed_folder(out: Path, seed: int) -> Path:
    return out / f"seed_{seed}"


def _streamed(folder: Path) -> Iterator[tuple[str, Path]]:
    """(path relative to ``folder``, path) of the files a unit and its driver exchange: all but
    the summary and partial files."""
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        rel = path.relative_to(folder).as_posix()
        if rel != SUMMARY and ".partial" not in path.name:
            yield rel, path


def snapshot(folder: Path, algo: str) -> tuple[dict[str, bytes], int]:
    """What a unit needs of a seed's folder to go on as ``train`` would in it (the streamed files
    but the checkpoints older than the newest whole one), and that checkpoint's steps (0: none)."""
    newest = latest_checkpoint(folder, algo)
    keep, steps = set(), 0
    if newest is not None:
        path, steps = newest
        keep = {path, path.with_name(f"{algo}_replay_buffer_{steps}_steps.pkl")}
    files = {
        rel: path.read_bytes() for rel, path in _streamed(folder) if not rel.startswith("checkpoints/") or path in keep
    }
    return files, steps


def write_whole(path: Path, data: bytes) -> None:
    """``data`` into ``path`` so that the file is there whole or as it was (fsynced)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    with partial.open("wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(partial, path)


class _Changes:
    """What changed in a folder since it was last taken: the files written (size or mtime new)
    and those removed (``train`` renames an evaluation log when it resumes)."""

    def __init__(self, folder: Path, known: dict[str, bytes]):
        self.folder = folder
        self.seen = {rel: self._stamp(folder / rel) for rel in known}

    @staticmethod
    def _stamp(path: Path) -> tuple[int, int]:
        info = path.stat()
        return info.st_size, info.st_mtime_ns

    def take(self) -> tuple[dict[str, bytes], list[str]]:
        written, present = {}, set()
        for rel, path in _streamed(self.folder):
            present.add(rel)
            stamp = self._stamp(path)
            if self.seen.get(rel) != stamp:
                written[rel], self.seen[rel] = path.read_bytes(), stamp
        removed = sorted(set(self.seen) - present)
        for rel in removed:
            del self.seen[rel]
        return written, removed


_END = object()


def train_unit(job: tuple[TrainConfig, dict[str, bytes], str]) -> Iterator[tuple[str, int, tuple, dict]]:
    """One executor unit: seed ``job[0].seed`` trained in a folder of its own, laid out from
    ``job[1]`` (``snapshot``'s files). Yields ``("checkpoint", steps, changes, {})`` after each
    checkpoint and ``("done", steps, changes, summary)`` at the end, ``changes`` the files
    written since the last item (path: bytes) and those removed (paths)."""
    from beetle_sim.experiments.train import train

    config, files, command = job
    with tempfile.TemporaryDirectory(prefix=f"beetle-sim-train-seed{config.seed}-") as tmp:
        folder = Path(tmp)
        for rel, data in files.items():
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            (folder / rel).write_bytes(data)
        changes = _Changes(folder, files)
        updates: queue.Queue = queue.Queue()
        stop = threading.Event()
        failure: list[BaseException] = []

        def run() -> None:  # training on a thread, so that this generator can yield while it goes
            try:
                summary = train(
                    config,
                    folder,
                    command=command,
                    # read here, on the training thread, while no file is being written
                    on_checkpoint=lambda steps: updates.put(("checkpoint", steps, changes.take(), {})),
                    should_stop=stop.is_set,
                )
                if not stop.is_set():
                    updates.put(("done", summary["timesteps"], changes.take(), summary))
            except BaseException as err:  # raised again by the generator, on the unit's own thread
                failure.append(err)
            finally:
                updates.put(_END)

        worker = threading.Thread(target=run, name=f"train-seed-{config.seed}")
        worker.start()
        try:
            while (item := updates.get()) is not _END:
                yield item
        finally:  # closed early (Ctrl-C, an error elsewhere): the training stops at its next step
            stop.set()
            worker.join()
        if failure:
            raise failure[0]


def unit_cpus(config: TrainConfig, nodes: list[int]) -> int:
    """CPUs a seed's run holds: one per env process with ``--vec subproc``, else one; at most a
    node's worth, so that every unit can be placed."""
    wanted = config.envs if config.vec == "subproc" and config.envs > 1 else 1
    return max(1, min(wanted, max(nodes)))


def train_seeds(config: TrainConfig, seeds: tuple[int, ...], out: Path, ex, command: str = "", progress=None) -> dict:
    """Train ``config`` once per seed into ``out/seed_S/`` on ``ex``; returns the seeds'
    summaries and their last evaluations' success, also written to ``out/seeds.json``."""
    from tqdm import tqdm

    out.mkdir(parents=True, exist_ok=True)
    configs = [replace(config, seed=s) for s in seeds]
    for c in configs:  # another run's folder is refused here, before any work
        prepare(c, seed_folder(out, c.seed), command)
    jobs, done = [], {}
    for c in configs:
        files, done[c.seed] = snapshot(seed_folder(out, c.seed), c.algo)
        jobs.append((c, files, command))
    summaries: dict[int, dict] = {}
    bar = tqdm(
        total=len(seeds) * config.timesteps, initial=min(sum(done.values()), len(seeds) * config.timesteps),
        desc=f"train {out.name}", unit="step", disable=None if progress is None else not progress,
    )  # fmt: skip
    with ex, bar:
        cpus = unit_cpus(config, ex.nodes())
        for i, (kind, steps, (written, removed), summary) in ex.stream(train_unit, jobs, cpus=cpus):
            seed = configs[i].seed
            folder = seed_folder(out, seed)
            for rel, data in written.items():
                write_whole(folder / rel, data)
            for rel in removed:
                (folder / rel).unlink(missing_ok=True)
            bar.update(max(min(steps, config.timesteps) - done[seed], 0))
            done[seed] = max(done[seed], steps)
            if kind == "done":
                summary = {**summary, "model": str(folder / "model.zip")}
                write_whole(folder / SUMMARY, (jsonio.dumps(summary, indent=1) + "\n").encode())
                summaries[seed] = summary
    return _seeds_summary(config, seeds, summaries, out)


def _seeds_summary(config: TrainConfig, seeds: tuple[int, ...], summaries: dict[int, dict], out: Path) -> dict:
    last = {s: (summaries[s].get("eval_success_rate") or [float("nan")])[-1] for s in seeds}
    values = [v for v in last.values() if v == v]
    result = {
        "algo": config.algo,
        "action_space": config.actions,
        "timesteps": config.timesteps,
        "seeds": list(seeds),
        "runs": {str(s): summaries[s] for s in seeds},
        "last_eval_success_rate": {str(s): v for s, v in last.items()},
        "mean_last_eval_success_rate": statistics.fmean(values) if values else float("nan"),
        "sd_last_eval_success_rate": statistics.stdev(values) if len(values) > 1 else float("nan"),
    }
    write_whole(out / "seeds.json", (jsonio.dumps(result, indent=1) + "\n").encode())
    return result
