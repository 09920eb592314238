"""Processes that never outlive the process that started them."""

from __future__ import annotations

import os
import signal
import sys


def _stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (state first), or None if gone."""
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _start_time(pid: int) -> str | None:
    fields = _stat(pid)
    return fields[19] if fields else None


def descendants(pid: int) -> list[int]:
    """Live processes below ``pid`` (Linux: from /proc; zombies are dead and left out), nearest
    first."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        fields = _stat(int(entry)) if entry.isdigit() else None
        if fields and fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(entry))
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

    marked = [f"{pid}:{started}" for pid in pids if (started := _start_time(pid)) is not None]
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
