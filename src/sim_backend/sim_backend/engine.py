"""The physics engine interface of the backend, and the factory behind the ``engine`` parameter (no rclpy).

The node (:mod:`sim_backend.node`) talks to its engine only through :class:`Engine`, so it never
branches on which engine runs. The engines:

- ``builtin``: :class:`sim_backend.simulator.Simulator` (the project's own careful but limited
  physics: the object is fixed, contact is frictionless, only the finger links touch it; the
  reference of the tests);
- ``mujoco``: :class:`sim_backend.mujoco_engine.MujocoEngine` (MuJoCo, its model built with MjSpec
  from the same YAML files: the object is a free body with friction on a table, the palm and the
  thumb collide with it, contact forces reach the arm).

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

ENGINES: tuple[str, ...] = ("builtin", "mujoco")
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

    movable_object: bool
    """Whether the object can move (be pushed, fall, be pulled): the hold test needs it."""

    def check_scene(self, p: dict[str, Any]) -> None:
        """ValueError (with the reason) unless the scene of the flat parameters ``p`` can be built."""
        ...

    def apply_scene(self, p: dict[str, Any]) -> None:
        """Take the run-time scene parameters of ``p`` (``object.*`` and the engine's own)."""
        ...

    def object_in_hand(self) -> FloatArray | None:
        """The object's centre in the hand frame H (m), or None without an object."""
        ...

    def object_world_pose(self) -> tuple[FloatArray, FloatArray] | None:
        """The object's centre (3,) and orientation quaternion (x, y, z, w) in the world now, or None."""
        ...

    def set_object_force(self, force: ArrayLike) -> None:
        """An external force (N, world frame) on the object's centre, held until changed."""
        ...

    def set_table(self, present: bool) -> None:
        """Put the table under the object back, or remove it (an engine without one ignores this)."""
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
    if name == "mujoco":
        from sim_backend.mujoco_engine import build_mujoco_engine

        return build_mujoco_engine(p)
    raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {name!r}")
