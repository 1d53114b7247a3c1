"""The PlanGrasp service's logic, without ROS: request message in, response message out.

:class:`PlannerService` is what the node serves and what ``grasp-plan --local`` runs, so the two
give identical numbers. :class:`ServiceSettings` gathers everything it needs from the flat
parameters of ``config/planner.yaml`` (the library's settings and the node's frames, quaternion
tolerance, markers); the node passes its declared parameters, :func:`default_parameters` reads the
file.

Pure: message types only, no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from grasp_common.arm_model import ArmModel, load_arm
from grasp_common.config import ConfigError, node_parameters
from grasp_common.hand_model import HandModel, load_hand

from grasp_planner.client import PARAMS_FILE
from grasp_planner.contacts import analyse
from grasp_planner.conversions import (
    PlanRequest,
    failure_response,
    parse_request,
    plan_response,
    reach_of,
)
from grasp_planner.errors import PlanningError
from grasp_planner.markers import MarkerStyle
from grasp_planner.planner import GraspPlan, plan_grasp, prepare
from grasp_planner.settings import NODE_NAME, PlannerConfig


def default_parameters() -> dict[str, Any]:
    """The node's parameters as ``config/planner.yaml`` gives them (what the node declares by default)."""
    return node_parameters(PARAMS_FILE, NODE_NAME)


@dataclass(frozen=True)
class ServiceSettings:
    """Everything :class:`PlannerService` needs, validated.

    Attributes
    ----------
    config : PlannerConfig
    hand : HandModel
    arm : ArmModel
    known_frames : tuple of str
        The world frame first, then its aliases.
    quaternion_tolerance : float
    refuse_unreachable : bool
        Answer plans the arm cannot reach with ``success`` false.
    markers : MarkerStyle
    """

    config: PlannerConfig
    hand: HandModel
    arm: ArmModel
    known_frames: tuple[str, ...]
    quaternion_tolerance: float
    refuse_unreachable: bool
    markers: MarkerStyle

    @property
    def world_frame(self) -> str:
        return self.config.world_frame

    @classmethod
    def from_parameters(cls, params: dict[str, Any]) -> ServiceSettings:
        """Validate flat parameters (both files' keys) and load the hand and arm models.

        Raises
        ------
        grasp_common.config.ConfigError
            Naming the invalid parameter or model file.
        """
        config = PlannerConfig.from_parameters(params)
        world = config.world_frame.strip()
        if not world or world != config.world_frame:
            raise ConfigError(f"parameter 'world_frame' must be a non-empty frame id without spaces, "
                              f"got {config.world_frame!r}")
        aliases = params.get("frame_aliases")
        if not isinstance(aliases, (list, tuple)) or not all(isinstance(a, str) for a in aliases):
            raise ConfigError(f"parameter 'frame_aliases' must be a list of frame ids, got {aliases!r}")
        frames = [world] + [a for a in aliases if a and a != world]
        if len(set(frames)) != len(frames):
            raise ConfigError(f"parameter 'frame_aliases' repeats a frame id: {list(aliases)}")
        tol = params.get("quaternion_tolerance")
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (math.isfinite(tol) and 0 < tol < 1):
            raise ConfigError(f"parameter 'quaternion_tolerance' must be a number in (0, 1), got {tol!r}")
        refuse = params.get("refuse_unreachable")
        if not isinstance(refuse, bool):
            raise ConfigError(f"parameter 'refuse_unreachable' must be true or false, got {refuse!r}")
        hand = load_hand(config.hand_file)
        arm = load_arm(config.arm_file)
        return cls(config=config, hand=hand, arm=arm, known_frames=tuple(frames),
                   quaternion_tolerance=float(tol), refuse_unreachable=refuse, markers=MarkerStyle.from_parameters(params))


@dataclass(frozen=True)
class Handled:
    """The outcome of one request: the response, and the plan and parsed request when there was a plan."""

    response: Any
    plan: GraspPlan | None = None
    request: PlanRequest | None = None


class PlannerService:
    """Answers PlanGrasp requests with the planner library (see the module docstring).

    Parameters
    ----------
    settings : ServiceSettings
    """

    def __init__(self, settings: ServiceSettings) -> None:
        self.settings = settings
        prepare(settings.hand, settings.config)  # the caches a first request would fill (cached per hand model)

    @classmethod
    def from_defaults(cls) -> PlannerService:
        """The service as the node runs it with the parameters of its files (``grasp-plan --local``)."""
        return cls(ServiceSettings.from_parameters(default_parameters()))

    def handle(self, request: Any) -> Handled:
        """Plan one ``PlanGrasp.Request``; never raises for a bad request (``success`` false and a message)."""
        s = self.settings
        try:
            req = parse_request(request, s.world_frame, s.known_frames, s.quaternion_tolerance)
            plan = plan_grasp(s.hand, req.center, req.axis, req.radius, alpha_mode=req.alpha_mode,
                              fingers=req.fingers, config=s.config, formulation=req.formulation)
        except PlanningError as exc:
            return Handled(failure_response(str(exc)))
        cfg = s.config
        analysis = analyse(s.hand, plan, cfg.contact_tolerance, req.height, cfg.mu if req.mu is None else req.mu,
                           cfg.friction_edges)
        if plan.formulation == "coupled" and not analysis.feasible:  # by construction it is: never answer otherwise
            worst = float(analysis.clearance.min()) * 1000.0
            return Handled(failure_response(
                f"coupled formulation: the plan found is not feasible (largest overlap {-worst:.3f} mm, limit "
                f"violations: {', '.join(plan.limit_violations) or 'none'}); refused"))
        reach = reach_of(s.arm, plan.cmc_world)
        return Handled(plan_response(plan, req, reach, s.refuse_unreachable, analysis), plan, req)
