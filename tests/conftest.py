import os

if os.environ.get("PYTEST_XDIST_WORKER"):
    # Under `pytest -n` (make test) each worker has about one core of its own: one BLAS, OpenMP
    # and torch thread each, set before numpy and torch load. Two workers each spinning two torch
    # threads made SB3's SAC test 8x slower than alone.
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

import signal
import time
from pathlib import Path

import pytest

from beetle_sim.processes import descendants
from beetle_sim.walker import Walker


@pytest.fixture(scope="module")
def walker() -> Walker:
    """One default beetle per test module; tests reset it before use."""
    return Walker()


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_the_suites_tmp(tmp_path_factory):
    """SB3's ``learn`` without a tensorboard folder configures its logger in a new
    ``$TMPDIR/SB3-<date>`` folder (``configure``'s default) and leaves it there: six tests did so on
    every run. ``SB3_LOGDIR`` sends them to pytest's own temporary folder."""
    os.environ["SB3_LOGDIR"] = str(tmp_path_factory.mktemp("sb3"))
    yield
    os.environ.pop("SB3_LOGDIR", None)


def _descendants(pid: int) -> list[tuple[int, str]]:
    """Live processes below ``pid``: (pid, command line)."""
    found = []
    for child in descendants(pid):
        try:
            command = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
        except OSError:
            continue  # ended meanwhile
        found.append((child, command))
    # multiprocessing's resource tracker lives exactly as long as this process (it exits on the
    # end of its pipe from us), so it does not outlive the suite.
    return [(p, c) for p, c in found if "resource_tracker" not in c]


def interruptible() -> None:
    """``preexec_fn`` for a child a test sends SIGINT: Ctrl-C's default action there, whatever
    this process inherited. A shell without job control starts ``cmd &`` with SIGINT ignored,
    and Python then keeps it ignored in every child, so the signal would be lost and the test
    fail by how the suite was launched (``nohup pytest &``), not by the code."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def pytest_sessionfinish(session, exitstatus):
    """Nothing outlives the suite: fail it if a test left a process behind."""
    if not Path("/proc").is_dir():
        return
    deadline = time.time() + 10.0  # pools that are shutting down get a moment
    left = _descendants(os.getpid())
    while left and time.time() < deadline:
        time.sleep(0.2)
        left = _descendants(os.getpid())
    if left:
        listing = "; ".join(f"{pid}: {cmd}" for pid, cmd in left)
        session.config.pluginmanager.get_plugin("terminalreporter").write_line(
            f"ERROR: the test suite left {len(left)} process(es) behind: {listing}", red=True
        )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


SHARED_FIXTURES = ("cluster", "small_sweep", "tiny_default")
"""Module fixtures that cost seconds to build (a two-node Ray cluster, a physics sweep): under
``pytest -n`` (``make test``), the tests that use one run on one worker (``--dist loadgroup``),
so it is built once, not once per worker."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        shared = [name for name in SHARED_FIXTURES if name in item.fixturenames]
        if shared:
            item.add_marker(pytest.mark.xdist_group(f"{item.module.__name__}:{shared[0]}"))
