"""Shared helpers of the app tests."""

from __future__ import annotations

import time
from collections.abc import Callable


def poll(cond: Callable[[], object], timeout: float, period: float = 0.02) -> bool:
    """True as soon as ``cond()`` holds, polling every ``period`` s for at most ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(period)
    return bool(cond())


def wait_for(cond: Callable[[], object], timeout: float = 30.0, period: float = 0.02) -> bool:
    """``poll`` with a generous deadline: the machine's cores are shared with other jobs and
    a first step may compile kernels; a condition that holds returns at once."""
    return poll(cond, timeout, period)
