"""Quoting untrusted input in messages: at most :data:`QUOTE_LIMIT` characters of it (no rclpy).

A refusal names what it refused, but a request can carry 10 kB in a frame id or a finger name:
messages quote at most the first 100 characters of any input, and say how much was left out.
"""

from __future__ import annotations

#: The most characters of one input a message quotes.
QUOTE_LIMIT = 100


def clip(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` itself when it has at most ``limit`` characters, else its first ``limit`` and a count of the rest."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"


def quote(value: object, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)``, clipped to ``limit`` characters (:func:`clip`)."""
    return clip(repr(value), limit)
