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


def call_answered(client: Any, request: Any, attempts: int = 3, each: float = 20.0) -> Any:
    """Call a service whose node a background executor spins; return the response or raise.

    A ready service (its request reader matched) may not have matched this client's response reader
    yet: that response is lost (seen under load), so an unanswered call is made again, ``attempts``
    times at most, ``each`` s apart (for idempotent services; :func:`grasp_common.ros.call_with_resend`
    is the same for a client that spins its own executor).
    """
    future = client.call_async(request)
    for _ in range(attempts - 1):
        if wait_for(future.done, each):
            break
        future = client.call_async(request)
    return wait_future(future, each)
