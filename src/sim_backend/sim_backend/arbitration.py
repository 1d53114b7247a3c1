"""Command arbitration: a device obeys its command topic only while exactly one publisher is on it (no rclpy).

Anyone on the ROS domain can publish on ``/manus/joint_commands``; a second commander next to the
driver would otherwise have its torques applied between the driver's. The backend (and the rule a
lab bridge implements, see the README's hardware contract) counts the publishers *matched* on each
command topic: with exactly one, its commands drive the device; with two or more, the device gets
zero torque, its commands are ignored and the backend reports an ERROR naming the publishers'
nodes, until the count is back to one. With none there is nothing to apply (and stale commands
time out to zero torque anyway).

:class:`CommandArbiter` holds that state for one topic; the node feeds it the matched count (from
the subscription's matched event) and the publishers' node names (from the ROS graph, which may
learn a new publisher's name a little after DDS has matched it), and asks :meth:`admit` for each
command. When a conflict ends, the reader may still hold commands the departed publisher sent
before it left: the next ``drain`` commands (the reader's history depth) are refused too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

UNKNOWN_MARK = "_UNKNOWN_"
"""What the rmw puts in a node's name or namespace before the graph has learnt it."""


@dataclass(frozen=True)
class Change:
    """A change of a topic's arbitration: ``conflict`` began (True) or ended (False); ``text`` says so."""

    conflict: bool
    text: str


class CommandArbiter:
    """Whether one command topic may drive its device (see the module docstring).

    Parameters
    ----------
    topic : the command topic (for messages)
    device : what it drives (for messages), e.g. ``arm``
    drain : commands refused after a conflict ends (>= the command reader's history depth)
    """

    def __init__(self, topic: str, device: str, drain: int = 0) -> None:
        if drain < 0:
            raise ValueError(f"drain must be >= 0, got {drain}")
        self.topic = topic
        self.device = device
        self.drain = int(drain)
        self._draining = 0
        self.matched = 0
        """Live publishers matched (matched minus not alive)."""
        self.not_alive = 0
        self.nodes: tuple[str, ...] = ()
        self.conflicts = 0
        self.ignored = 0

    @property
    def conflict(self) -> bool:
        """True while more than one publisher is matched: the device is held at zero torque."""
        return self.matched > 1

    @property
    def allowed(self) -> bool:
        """True while exactly one publisher is matched: its commands drive the device."""
        return self.matched == 1

    def set_nodes(self, nodes: Sequence[str]) -> bool:
        """The fully qualified names of the nodes publishing on the topic (from the ROS graph); a name
        the graph does not know yet (the rmw's ``_NODE_NAME_UNKNOWN_``) is left out. Returns whether
        the names changed."""
        known = tuple(sorted(n for n in nodes if UNKNOWN_MARK not in n))
        changed = known != self.nodes
        self.nodes = known
        return changed

    @property
    def unnamed(self) -> bool:
        """True while in conflict with some publisher not yet named (worth asking the graph again)."""
        return self.conflict and len(self.nodes) < self.matched + self.not_alive

    def update(self, matched: int, not_alive: int = 0) -> Change | None:
        """Take the current number of matched publishers, and how many of them DDS holds for not
        alive (a dead process whose participant has not yet timed out); return the change of state,
        if any. Only the live ones count."""
        if matched < 0 or not_alive < 0:
            raise ValueError(f"publisher counts must be >= 0, got {matched} matched, {not_alive} not alive")
        before = self.conflict
        self.not_alive = min(int(not_alive), int(matched))
        self.matched = int(matched) - self.not_alive
        if self.conflict and not before:
            self.conflicts += 1
            return Change(True, self.problem() or "")
        if before and not self.conflict:
            self._draining = self.drain
            dead = f" ({self.not_alive} more not alive, not counted)" if self.not_alive else ""
            return Change(False, f"{self.topic}: {self.matched} publisher(s) now{dead}; {self.device} commands "
                          "applied again")
        return None

    def admit(self) -> bool:
        """Whether the command just received may drive the device (call once per command)."""
        if self.conflict:
            return False
        if self._draining > 0:  # possibly the departed publisher's, still queued
            self._draining -= 1
            return False
        return True

    def problem(self) -> str | None:
        """The ERROR text while in conflict (naming the publishers' nodes), else None."""
        if not self.conflict:
            return None
        known = len(self.nodes)
        names = ", ".join(self.nodes) if self.nodes else "not yet known"
        more = f" (+{self.matched + self.not_alive - known} not yet named)" \
            if 0 < known < self.matched + self.not_alive else ""
        dead = f"; {self.not_alive} more not alive (not counted)" if self.not_alive else ""
        return (f"{self.matched} publishers on {self.topic} (nodes: {names}{more}{dead}): only one may command the "
                f"{self.device}; {self.device} at zero torque until one remains")
