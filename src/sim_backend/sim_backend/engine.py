"""The physics engine interface of the backend, and the factory behind the ``engine`` parameter (no rclpy).

The node (:mod:`sim_backend.node`) talks to its engine only through :class:`Engine`, so it never
branches on which engine runs. The engines:

- ``builtin``: :class:`sim_backend.simulator.Simulator` (the project's own careful but limited
  physics: the object is fixed, contact is frictionless, only the finger links touch it).

Every engine keeps time as ``steps * step_ns`` (integer nanoseconds) and is deterministic: the same
calls give bit-identical states.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim_backend.contact import Cylinder, WorldContact
from sim_backend.simulator import JointSnapshot

FloatArray = NDArray[np.float64]

ENGINES: tuple[str, ...] = ("builtin",)
"""The values of the backend's ``engine`` parameter."""

__all__ = ["ENGINES", "Engine", "WorldContact", "build_engine"]


class Engine(Protocol):
    """What the node needs of a physics engine (see the module docstring)."""

    name: str
    step_ns: int
    arm_joint_names: tuple[str, ...]
    hand_joint_names: tuple[str, ...]
    cylinder: Cylinder
    steps: int

    @property
    def time_ns(self) -> int:
        """Simulated time (ns) = steps x step_ns."""
        ...

    @property
    def failure(self) -> str | None:
        """Why the simulation cannot go on (e.g. the model went unstable), or None."""
        ...

    def step(self, n: int, arm_tau: ArrayLike | None = None, hand_tau20: ArrayLike | None = None) -> None:
        """Advance ``n`` physics steps with the given torques held (None: keep the previous ones)."""
        ...

    def arm_snapshot(self) -> JointSnapshot:
        """The arm's state now: positions, velocities, applied (saturated) torques."""
        ...

    def hand_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The hand's 20 positions, velocities and efforts (JOINT_NAMES order)."""
        ...

    def hand_snapshot(self) -> JointSnapshot:
        """The hand's state now as plain tuples (see :meth:`hand_arrays`)."""
        ...

    def world_contacts(self) -> list[WorldContact]:
        """The object's contacts after the last step, in the world frame."""
        ...

    def set_cylinder(self, cylinder: Cylinder) -> None:
        """Place (or, with ``present=False``, remove) the object."""
        ...

    def save_state(self) -> Any:
        """An opaque copy of the whole physical state (restore it with :meth:`restore_state`)."""
        ...

    def restore_state(self, state: Any) -> None:
        """Put the physical state back to a :meth:`save_state` copy (time keeps counting forward)."""
        ...


def build_engine(p: dict[str, Any]) -> Engine:
    """The engine the flat backend parameters ask for (``engine``, one of :data:`ENGINES`).

    Raises
    ------
    ValueError
        For an unknown engine or a scene or model the engine cannot build (with the reason).
    """
    name = str(p.get("engine", "builtin"))
    if name == "builtin":
        from sim_backend.simulator import build_simulator

        return build_simulator(p)
    raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {name!r}")
