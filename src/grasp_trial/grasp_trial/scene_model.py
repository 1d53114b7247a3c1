"""The trial's MuJoCo model (``model.xml``) and its picture of the grasp (``grasp.png``) (no rclpy).

The model is the one the backend's MuJoCo engine builds (:mod:`sim_backend.mujoco_engine`, from
the same YAML files, the trial's overrides and its scene), written as MJCF so that a lab can open
it in MuJoCo's viewer (``python -m mujoco.viewer --mjcf=model.xml``). The picture poses that model
as the trial ended its grasp (the recorded joint states, the object where the hold test found it)
and renders it offscreen with EGL, in a child process (a machine without EGL, or a driver crash,
only costs the picture: :func:`render_grasp` returns why).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

RENDER_TIMEOUT_S = 60.0
IMAGE_SIZE = (480, 640)   # height, width (px)

_RENDER = r"""
import json, sys
import mujoco, numpy as np
from PIL import Image
spec = json.load(open(sys.argv[1]))
m = mujoco.MjModel.from_xml_path(spec["model"])
d = mujoco.MjData(m)
for name, value in spec["joints"].items():
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    if j >= 0:
        n = 7 if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1
        d.qpos[m.jnt_qposadr[j]:m.jnt_qposadr[j] + n] = value
mujoco.mj_forward(m, d)
h, w = spec["size"]
r = mujoco.Renderer(m, h, w)
cam = mujoco.MjvCamera()
cam.lookat[:] = spec["lookat"]
cam.distance, cam.azimuth, cam.elevation = 0.45, 200.0, -35.0
r.update_scene(d, camera=cam)
Image.fromarray(r.render()).save(spec["png"])
"""


def scene_parameters(overrides: dict[str, Any], trial: Any) -> dict[str, Any]:
    """The backend's flat parameters of a trial: config/sim_backend.yaml, the overrides, the trial's object."""
    from grasp_planner.conversions import quaternion_from_axis
    from sim_backend.simulator import default_parameters

    p = default_parameters()
    p.update(overrides)
    p.update({"object.present": True, "object.position": [float(v) for v in trial.object_position],
              "object.orientation": [float(v) for v in quaternion_from_axis(trial.object_axis)],
              "object.radius": float(trial.radius), "object.height": float(trial.height)})
    return p


def write_model(path: Path, p: dict[str, Any]) -> Path:
    """Write the MuJoCo engine's model for the parameters ``p`` as MJCF; return the path."""
    from sim_backend.mujoco_engine import build_mujoco_engine

    path.write_text(build_mujoco_engine(p).mjcf())
    return path


def grasp_joints(arm_q: list[float], hand: dict[str, float], object_pose: tuple[list[float], list[float]] | None
                 ) -> dict[str, list[float]]:
    """The model's joint values for the arm angles, the hand's joint angles by name and the object's
    world pose ((x, y, z), (qx, qy, qz, qw)); the wrist holds the hand's orientation (-q1, -q2)."""
    joints: dict[str, list[float]] = {"shoulder": [arm_q[0]], "elbow": [arm_q[1]],
                                      "wrist1": [-arm_q[0]], "wrist2": [-arm_q[1]]}
    joints.update({n: [float(v)] for n, v in hand.items() if not n.startswith("thumb")})
    if object_pose is not None:
        (x, y, z), (qx, qy, qz, qw) = object_pose
        joints["object"] = [x, y, z, qw, qx, qy, qz]
    return joints


def render_grasp(model: Path, joints: dict[str, list[float]], lookat: list[float], png: Path) -> str | None:
    """Render the posed model offscreen (EGL) into ``png``; return None, or why no picture was made (one line)."""
    spec_path = png.with_suffix(".render.json")
    spec_path.write_text(json.dumps({"model": str(model), "joints": joints, "lookat": [float(v) for v in lookat],
                                     "size": list(IMAGE_SIZE), "png": str(png)}))
    env = {**os.environ, "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}
    try:
        res = subprocess.run([sys.executable, "-c", _RENDER, str(spec_path)], env=env, capture_output=True,
                             text=True, timeout=RENDER_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return f"no offscreen render: EGL did not answer within {RENDER_TIMEOUT_S:g} s"
    finally:
        spec_path.unlink(missing_ok=True)
    if res.returncode != 0 or not png.is_file():
        last = (res.stderr.strip().splitlines() or ["unknown error"])[-1]
        return f"no offscreen render on this machine (EGL): {last[:200]}"
    return None


def object_centre(joints: dict[str, list[float]], default: list[float]) -> list[float]:
    """Where the camera looks: the object's centre when posed, else ``default``."""
    obj = joints.get("object")
    return [float(v) for v in (obj[:3] if obj else np.asarray(default, dtype=float))]


def scene_files(output: Path, overrides: dict[str, Any], trial: Any, grasp_state: dict[str, Any] | None
                ) -> dict[str, Any]:
    """Write ``model.xml`` and, where EGL renders, ``grasp.png`` into ``output``; return what was written.

    ``grasp_state`` is the state right after the grasp as the hold test records it (``arm`` angles,
    ``hand`` joint angles by name, ``object`` pose); without it (the hold phase skipped) there is no
    picture, and the returned ``picture_reason`` says so.
    """
    p = scene_parameters(overrides, trial)
    model = write_model(output / "model.xml", p)
    out: dict[str, Any] = {"model": model.name, "picture": None, "picture_reason": None}
    if not grasp_state:
        out["picture_reason"] = "no state of the grasp's end to pose the model in (the hold phase did not run)"
        return out
    obj = grasp_state.get("object")
    joints = grasp_joints(list(grasp_state["arm"]), dict(grasp_state["hand"]),
                          (obj[0], obj[1]) if obj else None)
    png = output / "grasp.png"
    reason = render_grasp(model, joints, object_centre(joints, list(p["object.position"])), png)
    out["picture"] = png.name if reason is None else None
    out["picture_reason"] = reason
    return out
