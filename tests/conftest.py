import os
import time
from pathlib import Path

import pytest

from beetle_sim.walker import Walker


@pytest.fixture(scope="module")
def walker() -> Walker:
    """One default beetle per test module; tests reset it before use."""
    return Walker()


def _descendants(pid: int) -> list[tuple[int, str]]:
    """Live processes below ``pid`` (from /proc): (pid, command line)."""
    children: dict[int, list[int]] = {}
    commands: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            parent = int(stat.rsplit(")", 1)[1].split()[1])
            if stat.rsplit(")", 1)[1].split()[0] == "Z":
                continue  # a zombie is already dead, waiting to be reaped
            commands[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(parent, []).append(int(entry.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append((child, commands.get(child, "")))
            todo.append(child)
    # multiprocessing's resource tracker lives exactly as long as this process (it exits on the
    # end of its pipe from us), so it does not outlive the suite.
    return [(p, c) for p, c in found if "resource_tracker" not in c]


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
