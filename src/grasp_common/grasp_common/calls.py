"""Waiting for a service's response, re-sending the request: light (no rclpy import), so that
``ros2w`` starts fast; :func:`grasp_common.ros.call_with_resend` builds on it."""

from __future__ import annotations

import time
from typing import Any


def await_response(client: Any, executor: Any, request: Any, deadline: float, resend_after: float) -> Any | None:
    """Send ``request`` on a ready ``client`` and spin ``executor`` until its response.

    Returns None at ``deadline`` (``time.monotonic()``). A request unanswered after ``resend_after``
    s (``math.inf``: never) is sent again (see :func:`grasp_common.ros.call_with_resend`); one given
    up is removed from the client.
    """
    future = client.call_async(request)
    resend = time.monotonic() + resend_after
    try:
        while not future.done():
            now = time.monotonic()
            if now >= deadline:
                return None
            if now >= resend:
                client.remove_pending_request(future)
                future = client.call_async(request)
                resend = now + resend_after
            executor.spin_once(timeout_sec=min(deadline, resend) - now)
        return future.result()
    finally:
        if not future.done():
            client.remove_pending_request(future)
