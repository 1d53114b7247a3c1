"""The hand's joint structure as the driver sees it: names, actuation, coupling, fixed fingers, limits.

The DLR-HIT-Hand II has five fingers with four joints each, named ``{finger}_{abd,mcp,pip,dip}``
(20, finger-major). Abduction, MCP and PIP are actuated; the DIP is not: it follows the PIP 1:1
mechanically, so the driver never drives it (its command effort is always 0) and its desired angle
is the PIP's. The thumb is held in its fixed opposition posture. Everything comes from the same
hand YAML the planner uses, through :mod:`grasp_common.hand_model`. Pure module: numpy only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
BoolArray = NDArray[np.bool_]

ACTUATED_KINDS = ("abd", "mcp", "pip")
"""Joint kinds the driver commands torque on."""
COUPLED_KINDS = {"dip": "pip"}
"""Coupled joint kind -> the kind it follows 1:1."""


@dataclass(frozen=True)
class HandStructure:
    """Joint names, actuation, 1:1 coupling, fixed-posture fingers and joint limits.

    Attributes
    ----------
    joint_names : tuple of str
        All joints, ``{finger}_{kind}``, finger-major (the order of every array here).
    fingers : tuple of str
        Finger names in order.
    lower, upper : ndarray
        Joint limits (rad), one per joint.
    fixed_posture : dict
        Joint name -> angle (rad) for the joints of fingers held in a fixed posture (the thumb).
    """

    joint_names: tuple[str, ...]
    fingers: tuple[str, ...]
    lower: FloatArray
    upper: FloatArray
    fixed_posture: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(self.joint_names)
        if len(set(names)) != len(names):
            raise ValueError("hand structure: duplicate joint names")
        lower = np.asarray(self.lower, dtype=float).reshape(-1)
        upper = np.asarray(self.upper, dtype=float).reshape(-1)
        if lower.size != len(names) or upper.size != len(names):
            raise ValueError(f"hand structure: {len(names)} joints but {lower.size}/{upper.size} limits")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower <= upper)):
            raise ValueError("hand structure: joint limits must be finite with lower <= upper")
        index = {n: i for i, n in enumerate(names)}
        for n in names:
            finger, _, kind = n.rpartition("_")
            if finger not in self.fingers or not kind:
                raise ValueError(f"hand structure: joint {n!r} is not named {{finger}}_{{kind}} "
                                 f"with a finger of {list(self.fingers)}")
        coupled_to = np.arange(len(names))
        for n in names:
            finger, _, kind = n.rpartition("_")
            if kind in COUPLED_KINDS:
                leader = f"{finger}_{COUPLED_KINDS[kind]}"
                if leader not in index:
                    raise ValueError(f"hand structure: {n} is coupled to {leader}, which does not exist")
                coupled_to[index[n]] = index[leader]
        fixed = {}
        for n, v in dict(self.fixed_posture).items():
            if n not in index:
                raise ValueError(f"hand structure: fixed posture names an unknown joint {n!r}")
            if not np.isfinite(v):
                raise ValueError(f"hand structure: fixed posture of {n} is not finite")
            fixed[n] = float(v)
        for n, v in list(fixed.items()):  # a coupled joint of a fixed finger follows its leader
            leader = names[coupled_to[index[n]]]
            if leader != n and leader in fixed and abs(fixed[leader] - v) > 1e-12:
                raise ValueError(f"hand structure: fixed posture {n} = {v} differs from its coupled {leader}")
        for n in names:
            leader = names[coupled_to[index[n]]]
            if leader != n and leader in fixed and n not in fixed:
                fixed[n] = fixed[leader]
        lower.setflags(write=False)
        upper.setflags(write=False)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "fingers", tuple(self.fingers))
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "fixed_posture", fixed)
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_coupled_to", coupled_to)

    # ------------------------------------------------------------------ derived views
    @property
    def size(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def index(self, name: str) -> int:
        """Position of a joint in the arrays; raises KeyError for unknown names."""
        return self._index[name]  # type: ignore[attr-defined,no-any-return]

    def has(self, name: str) -> bool:
        """Whether ``name`` is one of the hand's joints."""
        return name in self._index  # type: ignore[attr-defined]

    def kind(self, name: str) -> str:
        """The joint's kind (``abd``, ``mcp``, ``pip``, ``dip``)."""
        return name.rpartition("_")[2]

    def finger_of(self, name: str) -> str:
        """The finger a joint belongs to."""
        return name.rpartition("_")[0]

    @property
    def coupled_to(self) -> IntArray:
        """Per joint, the index of the joint it follows (itself when independent)."""
        return self._coupled_to.copy()  # type: ignore[attr-defined,no-any-return]

    @property
    def actuated(self) -> BoolArray:
        """Mask of the joints the driver commands (not coupled)."""
        return self._coupled_to == np.arange(self.size)  # type: ignore[attr-defined,no-any-return]

    def leader(self, name: str) -> str:
        """The joint ``name`` follows (``name`` itself when it is actuated)."""
        return self.joint_names[int(self._coupled_to[self.index(name)])]  # type: ignore[attr-defined]

    def finger_indices(self, finger: str, *, actuated_only: bool = False) -> IntArray:
        """Indices of a finger's joints."""
        act = self.actuated
        return np.array([i for i, n in enumerate(self.joint_names)
                         if self.finger_of(n) == finger and (act[i] or not actuated_only)], dtype=np.intp)

    def couple(self, values: ArrayLike) -> FloatArray:
        """Return a copy with every coupled joint set to its leader's value (DIP := PIP)."""
        v = np.array(values, dtype=float).reshape(-1)
        return v[self._coupled_to]  # type: ignore[attr-defined,no-any-return]

    def fixed_values(self) -> tuple[IntArray, FloatArray]:
        """Indices and angles (rad) of the joints held in a fixed posture."""
        idx = np.array([self.index(n) for n in self.fixed_posture], dtype=np.intp)
        return idx, np.array(list(self.fixed_posture.values()), dtype=float)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_model(cls, model: Any, joint_names: Sequence[str] | None = None,
                   fingers: Sequence[str] | None = None) -> HandStructure:
        """Build from a :class:`grasp_common.hand_model.HandModel`.

        Parameters
        ----------
        model : HandModel
            Provides ``limits_of(joint_name) -> (lo, hi)`` (rad) and ``thumb_posture`` (kind -> rad).
        joint_names, fingers : sequence of str, optional
            Default: ``grasp_common.hand_model.JOINT_NAMES`` and ``FINGERS``.
        """
        from grasp_common import hand_model as hm

        names = tuple(joint_names if joint_names is not None else hm.JOINT_NAMES)
        fings = tuple(fingers if fingers is not None else hm.FINGERS)
        limits = [model.limits_of(n) for n in names]
        return cls(joint_names=names, fingers=fings,
                   lower=np.array([lo for lo, _ in limits], dtype=float),
                   upper=np.array([hi for _, hi in limits], dtype=float),
                   fixed_posture=_thumb_posture(model, names))


def _thumb_posture(model: Any, names: Sequence[str]) -> dict[str, float]:
    """The thumb's fixed posture (``HandModel.thumb_posture``, keyed by joint kind) by joint name."""
    posture = dict(model.thumb_posture)
    out = {f"thumb_{kind}": float(v) for kind, v in posture.items()}
    unknown = [n for n in out if n not in names]
    if unknown:
        raise ValueError(f"hand model: thumb posture names unknown joints {unknown}")
    return out
