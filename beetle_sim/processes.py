"""Worker processes that never outlive the process that started them."""

from __future__ import annotations

import ctypes
import os
import signal
import sys

_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """A process-pool initializer: on Linux the kernel kills this worker when its parent dies
    (``prctl(PR_SET_PDEATHSIG, SIGKILL)``), however the parent ends (SIGKILL included); a parent
    already gone before the call is caught by comparing ``parent`` with ``os.getppid()``."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)
