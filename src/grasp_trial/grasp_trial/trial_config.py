"""Trial definitions: the YAML files under ``config/trials/`` (one per case; copy one to add yours)."""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from grasp_common.config import ConfigError, config_dir, load_yaml, resolve

FINGER_ORDER = ("index", "middle", "ring", "little")
FORMULATIONS = ("", "paper", "coupled")
"""A trial's planner formulation: ``""`` = the planner's default."""


@dataclass(frozen=True)
class TrialConfig:
    """One reach-and-grasp trial (units: m, s; world frame = the MIT-Manus base frame)."""

    name: str
    description: str
    object_position: tuple[float, float, float]
    object_axis: tuple[float, float, float]
    radius: float
    height: float
    fingers: tuple[str, ...] = ()
    alpha_mode: str = ""
    formulation: str = ""
    start: tuple[float, float] = (-0.1, 0.1)
    reach_duration: float = 2.0
    settle_time: float = 1.0
    grasp_duration: float = 1.2
    clamp_to_limits: bool = False
    paper_reference: dict[str, list[float]] = field(default_factory=dict)
    source: str = ""
    engine: str = ""
    """The simulation backend's physics engine for this trial (builtin | mujoco; "" = trial.yaml's)."""

    @property
    def total_time(self) -> float:
        """Reach + settle + grasp, s (4.2 s for the paper's trial)."""
        return self.reach_duration + self.settle_time + self.grasp_duration

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (lists instead of tuples)."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrialConfig:
        """Inverse of :meth:`to_dict`."""
        kw = dict(d)
        for k in ("object_position", "object_axis", "fingers", "start"):
            if k in kw:
                kw[k] = tuple(kw[k])
        return cls(**kw)


def _floats(value: Any, n: int, where: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected {n} numbers, got {value!r}") from None
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise ConfigError(f"{where}: expected {n} finite numbers, got {value!r}")
    return out


def _positive(value: Any, where: str, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ConfigError(f"{where}: expected a {'non-negative' if allow_zero else 'positive'} number, got {value!r}")
    return v


def case_path(case: str) -> Path:
    """The trial file of a named case (``A`` -> ``config/trials/case_A.yaml``)."""
    path = config_dir() / "trials" / f"case_{case}.yaml"
    if not path.is_file():
        known = sorted(p.stem.removeprefix("case_") for p in (config_dir() / "trials").glob("case_*.yaml"))
        raise ConfigError(f"no trial case {case!r}; known cases: {', '.join(known)}")
    return path


def load_trial(path: str | os.PathLike[str]) -> TrialConfig:
    """Load and validate a trial file; :class:`ConfigError` names the offending field."""
    p = resolve(path)
    d = load_yaml(p)
    where = p.name
    try:
        obj = d["object"]
        arm = d.get("arm", {}) or {}
        hand = d.get("hand", {}) or {}
        planner = d.get("planner", {}) or {}
    except (KeyError, TypeError):
        raise ConfigError(f"{where}: missing 'object' section") from None
    for key in ("position", "radius"):
        if key not in obj:
            raise ConfigError(f"{where}: missing object.{key}")
    axis = _floats(obj.get("axis", [0.0, 0.0, 1.0]), 3, f"{where}: object.axis")
    if math.hypot(*axis) < 1e-9:
        raise ConfigError(f"{where}: object.axis must not be zero")
    fingers = tuple(str(f) for f in (planner.get("fingers") or ()))
    unknown = [f for f in fingers if f not in FINGER_ORDER]
    if unknown:
        raise ConfigError(f"{where}: planner.fingers: unknown finger(s) {unknown}; known: {list(FINGER_ORDER)}")
    alpha_mode = str(planner.get("alpha_mode", "") or "")
    if alpha_mode not in ("", "fixed", "free"):
        raise ConfigError(f"{where}: planner.alpha_mode must be fixed or free, got {alpha_mode!r}")
    formulation = str(planner.get("formulation", "") or "")
    if formulation not in FORMULATIONS:
        raise ConfigError(f"{where}: planner.formulation must be paper or coupled, got {formulation!r}")
    clamp = hand.get("clamp_to_limits", False)
    if not isinstance(clamp, bool):
        raise ConfigError(f"{where}: hand.clamp_to_limits must be true or false, got {clamp!r}")
    ref = d.get("paper_reference") or {}
    engine = str(d.get("engine", "") or "")
    if engine not in ("", "builtin", "mujoco"):
        raise ConfigError(f"{where}: engine must be builtin or mujoco, got {engine!r}")
    return TrialConfig(
        name=str(d.get("name", p.stem)),
        description=str(d.get("description", "")),
        object_position=_floats(obj["position"], 3, f"{where}: object.position"),  # type: ignore[arg-type]
        object_axis=axis,  # type: ignore[arg-type]
        radius=_positive(obj["radius"], f"{where}: object.radius"),
        height=_positive(obj.get("height", 0.2), f"{where}: object.height"),
        fingers=fingers,
        alpha_mode=alpha_mode,
        formulation=formulation,
        start=_floats(arm.get("start", [-0.1, 0.1]), 2, f"{where}: arm.start"),  # type: ignore[arg-type]
        reach_duration=_positive(arm.get("reach_duration", 2.0), f"{where}: arm.reach_duration"),
        settle_time=_positive(arm.get("settle_time", 1.0), f"{where}: arm.settle_time", allow_zero=True),
        grasp_duration=_positive(hand.get("grasp_duration", 1.2), f"{where}: hand.grasp_duration"),
        clamp_to_limits=clamp,
        paper_reference={k: [float(v) for v in vals] for k, vals in ref.items()},
        source=str(p),
        engine=engine,
    )
