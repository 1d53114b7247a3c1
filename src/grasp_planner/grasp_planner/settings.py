"""The planner's settings, read from ``config/planner.yaml`` (the node's ROS parameter file).

The node passes its declared parameters (YAML defaults plus overrides) to
:func:`PlannerConfig.from_parameters`; the CLI and library callers use
:func:`load_planner_config`. No default number lives in code: it is all in the YAML file.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from grasp_common.config import ConfigError, ParamReader, node_parameters, resolve
from grasp_common.hand_model import LONG_FINGERS

from grasp_planner.coupled import CoupledOptions
from grasp_planner.optimizer import SolverOptions

NODE_NAME = "grasp_planner"
ALPHA_MODES = ("fixed", "free")
FORMULATIONS = ("paper", "coupled")
"""``paper``: the paper's chain (links tangent, DIP = PIP commanded); ``coupled``: DIP = PIP in the
optimization, no link penetrating the object (:mod:`grasp_planner.coupled`)."""


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the planner needs besides the hand and the object.

    Attributes
    ----------
    hand_file, arm_file, world_frame : str
    fingers : tuple[str, ...]
        Fingers of the objective's sum.
    alpha_mode : {"fixed", "free"}
    alpha_bounds : tuple[float, float]
        Allowed alpha, rad.
    axis_plane_tolerance : float
        Max angle (rad) of the object's axis out of the palm plane.
    enforce_limits : bool
    limit_tolerance : float
        Rad of slack before an angle counts as a limit violation.
    solver : SolverOptions
    formulation : {"paper", "coupled"}
        The default formulation.
    coupled : CoupledOptions
        The coupled formulation's solver settings.
    mu : float
        Default Coulomb friction coefficient of the grasp quality.
    friction_edges : int
        Edges of the linearized friction cones (8: part of the quality's definition).
    contact_tolerance : float
        A link within this distance (m) of the surface touches it; a plan is feasible when no link
        overlaps the object by more than this.
    """

    hand_file: str
    arm_file: str
    world_frame: str
    fingers: tuple[str, ...]
    alpha_mode: str
    alpha_bounds: tuple[float, float]
    axis_plane_tolerance: float
    enforce_limits: bool
    limit_tolerance: float
    solver: SolverOptions
    formulation: str
    coupled: CoupledOptions
    mu: float
    friction_edges: int
    contact_tolerance: float

    @classmethod
    def from_parameters(cls, params: dict[str, Any], source: str = "parameters") -> PlannerConfig:
        """Build from a flat parameter mapping (dotted keys ``solver.*``), as ROS declares them.

        Raises
        ------
        grasp_common.config.ConfigError
            Naming the missing or invalid parameter.
        """

        rd = ParamReader(params, source)
        get, num, integer = rd.get, rd.number, rd.integer

        raw_fingers = get("fingers")
        if isinstance(raw_fingers, str):
            raw_fingers = [raw_fingers]
        fingers = tuple(str(f) for f in raw_fingers)
        bad = [f for f in fingers if f not in LONG_FINGERS]
        if bad or not fingers or len(set(fingers)) != len(fingers):
            raise ConfigError(
                f"{source}: parameter 'fingers' must list distinct fingers among {', '.join(LONG_FINGERS)}, got {list(fingers)}"
            )
        mode = str(get("alpha_mode"))
        if mode not in ALPHA_MODES:
            raise ConfigError(f"{source}: parameter 'alpha_mode' must be 'fixed' or 'free', got {mode!r}")
        b = get("alpha_bounds_deg")
        try:  # a list from YAML, an array.array from a ROS double-array parameter
            lo, hi = (float(x) for x in b)
        except (TypeError, ValueError):
            raise ConfigError(f"{source}: parameter 'alpha_bounds_deg' must be [lo, hi] in degrees, got {b!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and -90.0 < lo <= hi < 90.0):
            raise ConfigError(f"{source}: parameter 'alpha_bounds_deg' needs -90 < lo <= hi < 90, got {list(b)}")
        try:
            solver = SolverOptions(
                grid_d=integer("solver.grid_d"), grid_alpha=integer("solver.grid_alpha"),
                n_starts=integer("solver.n_starts"), fd_step_d=num("solver.fd_step_d", True),
                fd_step_alpha=num("solver.fd_step_alpha", True), xtol_d=num("solver.xtol_d", True),
                xtol_alpha=num("solver.xtol_alpha", True), max_iter=integer("solver.max_iter"),
                method=str(get("solver.method")), nm_xatol=num("solver.nm_xatol", True),
                nm_fatol=num("solver.nm_fatol", True), chunk_points=integer("solver.chunk_points"),
            )
            coupled = CoupledOptions(
                xtol_angle=num("solver.coupled_xtol_angle", True), xtol_interior=num("solver.coupled_xtol_interior", True),
                xtol_d=num("solver.coupled_xtol_d", True), xtol_alpha=num("solver.coupled_xtol_alpha", True),
                zoom_points=integer("solver.coupled_zoom_points"), max_iter=integer("solver.coupled_max_iter"),
            )
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(f"{source}: {exc}") from None
        formulation = str(get("formulation"))
        if formulation not in FORMULATIONS:
            raise ConfigError(f"{source}: parameter 'formulation' must be one of {', '.join(FORMULATIONS)}, "
                              f"got {formulation!r}")
        mu = num("quality.mu")
        if not (math.isfinite(mu) and mu >= 0.0):
            raise ConfigError(f"{source}: parameter 'quality.mu' must be a finite number >= 0, got {mu}")
        edges = integer("quality.friction_edges")
        if edges < 3:
            raise ConfigError(f"{source}: parameter 'quality.friction_edges' must be >= 3, got {edges}")
        ctol = num("contact_tolerance", True)
        enforce = get("enforce_limits")
        if not isinstance(enforce, bool):
            raise ConfigError(f"{source}: parameter 'enforce_limits' must be true or false, got {enforce!r}")
        return cls(
            hand_file=str(get("hand_file")), arm_file=str(get("arm_file")), world_frame=str(get("world_frame")),
            fingers=fingers, alpha_mode=mode, alpha_bounds=(math.radians(lo), math.radians(hi)),
            axis_plane_tolerance=math.radians(num("axis_plane_tolerance_deg")), enforce_limits=enforce,
            limit_tolerance=math.radians(num("limit_tolerance_deg")), solver=solver, formulation=formulation,
            coupled=coupled, mu=mu, friction_edges=edges, contact_tolerance=ctol,
        )


# Resolving a config name (grasp_common.config.resolve) searches folders: ~50 us. Its result is
# memoized per (name, working directory, GRASP_CONFIG_DIR); the file's stat is checked each call.
_RESOLVED: dict[tuple[str, str, str | None], str] = {}


def file_version(path: str | os.PathLike[str]) -> tuple[str, int, int, int] | None:
    """``(resolved path, mtime_ns, size, inode)`` of a config file; None if it cannot be stat'ed.

    A cache keyed on this reloads a file whenever it changes.
    """
    name = os.fspath(path)
    try:
        key = (name, os.getcwd(), os.environ.get("GRASP_CONFIG_DIR"))
    except OSError:  # the working directory was removed
        return None
    resolved = _RESOLVED.get(key)
    if resolved is None:
        try:
            resolved = str(resolve(name))
        except ConfigError:
            return None
        if len(_RESOLVED) > 256:
            _RESOLVED.clear()
        _RESOLVED[key] = resolved
    try:
        st = os.stat(resolved)
    except OSError:
        _RESOLVED.pop(key, None)
        return None
    return resolved, st.st_mtime_ns, st.st_size, st.st_ino


@lru_cache(maxsize=8)
def _load(path: str, version: tuple[str, int, int, int] | None) -> PlannerConfig:
    return PlannerConfig.from_parameters(node_parameters(path, NODE_NAME), source=path)


def load_planner_config(path: str | os.PathLike[str] = "planner.yaml") -> PlannerConfig:
    """Read the planner's settings from a ROS parameter file (``config/planner.yaml``).

    Cached: the file is read again only when it changes (modification time, size, inode).
    """
    name = os.fspath(path)
    version = file_version(name)
    if version is None:  # missing or unreadable: let the loader raise its ConfigError
        return PlannerConfig.from_parameters(node_parameters(name, NODE_NAME), source=name)
    return _load(name, version)


#: Seconds between two looks at ``planner.yaml`` by :func:`default_planner_config`.
DEFAULT_CONFIG_RECHECK = 1.0
_default: tuple[float, PlannerConfig] | None = None  # (time.monotonic() of the last look, its config)


def default_planner_config() -> PlannerConfig:
    """:func:`load_planner_config` of ``planner.yaml``, the planner's settings when a call names none.

    Looked up again (the file's stat, the working directory) at most every
    :data:`DEFAULT_CONFIG_RECHECK` s, so that a plan makes no system call: a changed file is
    picked up within that time.
    """
    global _default
    now = time.monotonic()
    cached = _default
    if cached is not None and now - cached[0] < DEFAULT_CONFIG_RECHECK:
        return cached[1]
    cfg = load_planner_config()
    _default = (now, cfg)
    return cfg
