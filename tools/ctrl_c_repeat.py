"""Interrupt ``beetle-sim characterize`` on embedded Ray N times; count how each run ended.

    .venv/bin/python tools/ctrl_c_repeat.py 10

Each run: start the command (8 beetles, 2 workers), wait for its first Ray worker and 2 s more,
send SIGINT, and record the exit status (130: interrupted cleanly; -11: a crash at exit) and the
seconds from the signal to the exit. A run starts only once the last one's Ray processes are
gone. The child gets SIGINT's default action whatever this process inherited.
"""

from __future__ import annotations

import collections
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMAND = [sys.executable, "-m", "beetle_sim.experiments.cli", "characterize", "--beetles", "8", "--stimuli", "300"]


def _ray_processes() -> bool:
    return bool(subprocess.run(["pgrep", "-f", "ray::"], capture_output=True, text=True).stdout.strip())


def _wait(condition, seconds: float) -> None:
    deadline = time.time() + seconds
    while not condition() and time.time() < deadline:
        time.sleep(0.1)


def once(out: Path) -> tuple[int, float]:
    _wait(lambda: not _ray_processes(), 30.0)
    proc = subprocess.Popen(
        [*COMMAND, "--workers", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    _wait(_ray_processes, 60.0)
    time.sleep(2.0)
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    return proc.returncode, time.time() - sent


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    codes = collections.Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            code, seconds = once(Path(tmp) / f"run{i}")
            codes[code] += 1
            print(f"run {i}: exit status {code}, {seconds:.1f} s after SIGINT", flush=True)
    print("exit statuses:", dict(codes))


if __name__ == "__main__":
    main()
