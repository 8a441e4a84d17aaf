"""What an arm carries beyond its URDF: a payload at the tool, rotor inertia at the joints.

The payload is a solid sphere rigidly fixed to the tool frame; its inertia is added to the body
of the joint that carries that frame (``pin.Inertia`` addition), so Pinocchio's ABA and RNEA see
it exactly. Controllers keep the nominal robot, so for them the payload is unknown dynamics.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError

from .robot import Robot

__all__ = ["with_payload", "with_armature", "tool_frame"]


def tool_frame(robot: Robot) -> str:
    """The name of the frame a payload goes on by default.

    ``robot.tool_frame`` when set (the registry sets it, e.g. ``"tool0"`` on a UR arm);
    otherwise the body frame attached to the last joint that lies farthest from that joint's
    origin (the end of the chain), or the last joint's own frame.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    str
    """
    model = robot.model
    if robot.tool_frame and model.existFrame(robot.tool_frame):
        return robot.tool_frame
    last = model.njoints - 1
    best, best_d = model.names[last], -1.0
    for f in model.frames:
        if f.parentJoint == last and f.type in (pin.FrameType.BODY, pin.FrameType.JOINT):
            d = float(np.linalg.norm(f.placement.translation))
            if d > best_d:
                best, best_d = f.name, d
    return best


def frame_id(robot: Robot, name: str) -> int:
    """The index of the frame ``name``; where a joint and a body share it (SO-100's
    "gripper"), the body's."""
    model = robot.model
    hits = [i for i, f in enumerate(model.frames) if f.name == name]
    if len(hits) > 1:
        bodies = [i for i in hits if model.frames[i].type == pin.FrameType.BODY]
        hits = bodies or hits
    return hits[0] if hits else model.getFrameId(name)


def with_payload(
    robot: Robot,
    mass: float,
    *,
    frame: str | None = None,
    offset: Sequence[float] = (0.0, 0.0, 0.0),
    radius: float = 0.05,
) -> Robot:
    """A copy of ``robot`` carrying a payload at its tool.

    Parameters
    ----------
    robot : Robot
    mass : float
        Payload mass, kg (0 returns an unchanged copy).
    frame : str, optional
        The frame it is fixed to; default :func:`tool_frame`.
    offset : sequence of 3 float
        Position of the payload's centre in that frame, m.
    radius : float
        Radius of the solid sphere whose inertia (``2/5 m r^2``) the payload has, m.

    Returns
    -------
    Robot
        Named ``"<name>+<mass>kg"``.

    Raises
    ------
    rbfnn.errors.ParameterError
        Negative or non-finite mass or radius, a bad offset, or an unknown frame.
    """
    mass = float(mass)
    if not np.isfinite(mass) or mass < 0:
        raise ParameterError(
            f"The 'mass' parameter of with_payload must be a non-negative mass in kg. Got "
            f"{mass} instead."
        )
    radius = float(radius)
    if not np.isfinite(radius) or radius < 0:
        raise ParameterError(
            f"The 'radius' parameter of with_payload must be non-negative. Got {radius} instead."
        )
    off = np.asarray(offset, dtype=float)
    if off.shape != (3,) or not np.all(np.isfinite(off)):
        raise ParameterError(
            f"The 'offset' parameter of with_payload must be 3 finite numbers (m). Got "
            f"{list(np.ravel(off))} instead."
        )
    name = frame or tool_frame(robot)
    model = robot.model
    if not model.existFrame(name):
        known = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        raise ParameterError(
            f"The 'frame' parameter of with_payload must name a frame of {robot.name!r}. Got "
            f"{name!r} instead; body frames are {known[-8:]} (last 8)."
        )
    out = robot.copy()
    if mass == 0:
        return out
    f = out.model.frames[frame_id(out, name)]
    centre = f.placement.act(off)  # in the parent joint's frame
    sphere = pin.Inertia(mass, centre, np.eye(3) * (0.4 * mass * radius**2))
    out.model.inertias[f.parentJoint] = out.model.inertias[f.parentJoint] + sphere
    out.data = out.model.createData()
    out.name = f"{robot.name}+{mass:g}kg"
    return out


def with_armature(robot: Robot, armature: np.ndarray) -> Robot:
    """A copy of ``robot`` whose joints carry ``armature`` more rotor inertia.

    A geared motor's rotor inertia ``J_m`` reflected through its gear ratio ``N`` is ``N^2 J_m``
    at the joint; Pinocchio's ABA, RNEA and CRBA include ``model.armature``.

    Parameters
    ----------
    robot : Robot
    armature : numpy.ndarray, shape (nv,)
        kg m^2 (kg on a prismatic joint), added to the model's own armature.

    Returns
    -------
    Robot
        A copy; ``robot`` is unchanged.
    """
    armature = np.asarray(armature, dtype=float)
    if armature.shape != (robot.nv,) or not np.all(np.isfinite(armature) & (armature >= 0)):
        raise ParameterError(
            f"The 'armature' of {robot.name} must be {robot.nv} finite values >= 0 (kg m^2). "
            f"Got {armature.tolist()} instead."
        )
    out = robot.copy()
    out.model.armature = np.asarray(out.model.armature) + armature
    return out
