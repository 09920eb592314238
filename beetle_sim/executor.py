"""One executor for every parallel command: Ray.

``Executor(workers, address)`` runs units of work (a node's share of a sweep's beetles, one beetle
of a characterisation) and streams what they produce back to the caller, in the order it is
produced:

- one worker and no address: the units run here, in this process, one after another (a single
  trial, ``make demo`` and ``--workers 1`` never start Ray);
- otherwise an embedded local Ray instance with ``workers`` CPUs, started on first use and shut
  down on close, or the running cluster at ``address`` (``--address``, or ``RAY_ADDRESS``),
  joined and left running. Each unit is one Ray task holding the CPUs it asks for.

A unit's function may be a generator: its items reach the driver as they are yielded (a Ray
streaming generator), so the driver, and only the driver, writes each result as it arrives and a
cluster needs no shared filesystem. A unit whose node dies is retried on another (Ray's
``max_retries``) and starts again from its beginning: its items may arrive twice, identical
(same seeds), and the caller keys them (a sweep's records by beetle and trial).

Every task first checks that its worker runs the driver's beetle-sim: the version, a hash of its
source and one of the model files (:func:`fingerprint`); a worker that differs is refused with
both named.
"""

from __future__ import annotations

import functools
import inspect
import os
import socket
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from typing import Any

MAX_RETRIES = 3
"""Times a unit is rerun after its worker or node dies (errors the unit raises are not retried)."""
EMBEDDED_SYSTEM_CONFIG = {
    # Ray lowers its workers' priority (niceness 15) by default; here they are the work.
    "worker_niceness": 0,
    # Ray ends a worker idle for 1 s past its soft limit (e.g. the one left over while a unit
    # holds both CPUs), and the next batch of units then waits for a new one to start and import
    # beetle-sim and MuJoCo (~3 s): the bench's batches, a --vary sweep's variants, a bank's
    # rounds. The workers are kept until the instance shuts down instead (tests/test_executor.py).
    "idle_worker_killing_time_threshold_ms": 3_600_000,
}
"""The embedded local instance's settings (a joined cluster keeps its own)."""


@functools.cache
def fingerprint() -> dict:
    """This process's beetle-sim: its version and the SHA-256 of its source and of every model file
    it loads."""
    from beetle_sim import __version__
    from beetle_sim.model_files import assets_dir, files_sha256, source_sha256

    root = assets_dir()
    paths = sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
    return {
        "version": __version__,
        "source_sha256": source_sha256(),
        "assets_sha256": files_sha256(root, [p.relative_to(root).as_posix() for p in paths]),
    }


class EnvironmentMismatch(ValueError):
    """A worker whose beetle-sim (version, source or model files) is not the driver's."""


def _describe(print_: dict) -> str:
    return (
        f"beetle-sim {print_['version']} with source {print_['source_sha256'][:12]} "
        f"and assets {print_['assets_sha256'][:12]}"
    )


def check_fingerprint(expected: dict) -> None:
    """Refuse to work for a driver whose beetle-sim differs from this process's."""
    mine = fingerprint()
    if mine != expected:
        raise EnvironmentMismatch(
            f"worker {socket.gethostname()} (pid {os.getpid()}) runs {_describe(mine)}, the driver "
            f"{_describe(expected)}: install the same beetle-sim on every node"
        )


def _get(ray, refs):
    """``ray.get``, a unit's own error raised as itself (not wrapped in Ray's), so a bad input
    stays the one-line error it is here."""
    try:
        return ray.get(refs)
    except ray.exceptions.RayTaskError as err:
        cause = getattr(err, "cause", None)
        if isinstance(cause, Exception):
            raise cause from None
        raise


def _cpu_nodes(ray) -> list[tuple[str, int]]:
    """(node id, CPUs) of every live node that can take a unit."""
    nodes = [(n["NodeID"], int(n["Resources"].get("CPU", 0))) for n in ray.nodes() if n.get("Alive")]
    return [(node, cpus) for node, cpus in nodes if cpus >= 1]


def _unit(expected: dict, fn: Callable, arg) -> Iterator:
    """What a task runs: the check, then the unit, its items one by one."""
    check_fingerprint(expected)
    result = fn(arg)
    if inspect.isgenerator(result):
        yield from result
    else:
        yield result


class Executor:
    """Runs units here (``workers = 1``, no address) or as Ray tasks; see the module docstring."""

    def __init__(self, workers: int = 1, address: str | None = None):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"--workers must be a positive integer, got {workers!r}")
        self.workers = workers
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        self.local = workers == 1 and self.address is None
        self._owns_ray = False
        self._guard = None
        self._stopping: threading.Thread | None = None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _ray(self):
        import ray

        if self._stopping is not None:
            raise RuntimeError("this executor was released: no more work can run on it")
        if not ray.is_initialized():
            options = {"include_dashboard": False, "logging_level": "ERROR", "log_to_driver": False}
            if self.address is not None:
                ray.init(address=self.address, **options)
            else:
                from beetle_sim.processes import descendants, guard

                linux = sys.platform.startswith("linux")
                before = set(descendants(os.getpid())) if linux else set()
                # address="local": a new instance of our own, even where `ray start` (or a
                # test's Cluster) left /tmp/ray/ray_current_cluster, which address=None joins.
                ray.init(address="local", num_cpus=self.workers, _system_config=EMBEDDED_SYSTEM_CONFIG, **options)
                self._owns_ray = True
                if linux:
                    # The kernel ends gcs_server and the raylet with us; Ray's agents below the
                    # raylet would linger a minute after a SIGKILL of this process: a guard ends them.
                    self._guard = guard([p for p in descendants(os.getpid()) if p not in before])
            self._check_nodes(ray)
        return ray

    @staticmethod
    def _check_nodes(ray) -> None:
        """Before any work: one check task pinned to every node with CPUs, so a node with another
        beetle-sim is refused at the start (every task checks again, for nodes that join later)."""
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        check = ray.remote(num_cpus=1, max_retries=0)(check_fingerprint)
        pinned = (NodeAffinitySchedulingStrategy(node, soft=False) for node, _ in _cpu_nodes(ray))
        _get(ray, [check.options(scheduling_strategy=strategy).remote(fingerprint()) for strategy in pinned])

    def start(self) -> None:
        """Start or join Ray now (else on first use) and check every node's beetle-sim."""
        if not self.local:
            self._ray()

    def nodes(self) -> list[int]:
        """The CPUs of each node that can take work: ``[1]`` here, ``[workers]`` for the embedded
        instance, every live node's CPUs on a cluster."""
        if self.local:
            return [1]
        return [cpus for _, cpus in _cpu_nodes(self._ray())] or [1]

    def stream(self, fn: Callable, units: Iterable, cpus: int = 1) -> Iterator[tuple[int, Any]]:
        """``(unit index, item)`` for every item every unit produces, as produced. ``fn`` is a
        module-level function (workers import it by name) of one picklable argument; each unit
        holds ``cpus`` CPUs of its node while it runs."""
        units = list(units)
        expected = fingerprint()
        if self.local:
            for i, unit in enumerate(units):
                for item in _unit(expected, fn, unit):
                    yield i, item
            return
        ray = self._ray()
        remote = ray.remote(num_cpus=cpus, max_retries=MAX_RETRIES)(_unit)
        generators = [remote.remote(expected, fn, unit) for unit in units]
        index = {id(g): i for i, g in enumerate(generators)}
        pending = list(generators)
        try:
            while pending:
                [ready], _ = ray.wait(pending, num_returns=1)
                try:
                    ref = next(ready)
                except StopIteration:
                    pending.remove(ready)
                    continue
                yield index[id(ready)], _get(ray, ref)
        except BaseException:  # an error, Ctrl-C or a closed stream: stop the rest now
            for g in pending:
                ray.cancel(g, force=True)
            raise

    def release(self) -> None:
        """No more work will run: the embedded Ray instance starts shutting down now, in the
        background (its processes take ~1.3 s to stop), while this thread goes on, e.g. writing
        the outputs; ``close`` waits for it. A joined cluster is left at ``close``."""
        if self._owns_ray and self._stopping is None:
            import ray

            self._stopping = threading.Thread(target=ray.shutdown, name="ray-shutdown")
            self._stopping.start()

    def close(self) -> None:
        if self._stopping is not None:
            self._stopping.join()
            self._owns_ray = False
        if self._owns_ray:
            import ray

            ray.shutdown()
            self._owns_ray = False
        if self._guard is not None:  # whatever the shutdown left goes now
            self._guard.stdin.close()
            self._guard.wait()
            self._guard = None
