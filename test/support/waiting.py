"""Polling helpers for tests (never a fixed sleep)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def wait_for(predicate: Callable[[], Any], timeout: float = 10.0, interval: float = 0.01) -> bool:
    """Poll ``predicate`` until it is truthy or ``timeout`` (s) passes; return whether it became true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())


def wait_future(future: Any, timeout: float = 10.0) -> Any:
    """Wait for an rclpy Future completed by a spinning executor; return its result or raise."""
    if not wait_for(future.done, timeout):
        raise TimeoutError(f"future not done after {timeout} s")
    return future.result()
