"""Processes that never outlive the process that started them."""

from __future__ import annotations

import os
import signal
import sys


def _start_time(pid: int) -> str | None:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def descendants(pid: int) -> list[int]:
    """Live processes below ``pid`` (Linux: from /proc), nearest first."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                parent = int(open(f"/proc/{entry}/stat").read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(parent, []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(0), []):
            found.append(child)
            todo.append(child)
    return found


def guard(pids: list[int]):
    """A watchdog process that SIGKILLs ``pids`` once this process is gone, however it ends
    (SIGKILL included: it waits on a pipe from us, which the kernel closes). Closing the returned
    process's stdin ends it the same way. Each pid is killed only while it is still the process it
    was (same start time), never a process that reused its number."""
    import subprocess

    marked = [f"{pid}:{_start_time(pid)}" for pid in pids if _start_time(pid) is not None]
    return subprocess.Popen(
        # This file as a plain script (-I -S: no site, no beetle_sim import): a small process.
        [sys.executable, "-I", "-S", __file__, *marked],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # a Ctrl-C in the terminal is for the driver, not for the guard
    )


def _guard_main(marked: list[str]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.stdin.buffer.read()  # returns at EOF: the driver closed the pipe or died
    for item in marked:
        pid, started = item.split(":", 1)
        if _start_time(int(pid)) == started:
            try:
                os.kill(int(pid), signal.SIGKILL)
            except ProcessLookupError:
                pass


if __name__ == "__main__":
    _guard_main(sys.argv[1:])
