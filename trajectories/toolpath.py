"""Periodic tool paths in Cartesian space, and the joint references that trace them.

A user's task is often a repeated motion of the tool: a circle, a figure eight. A
:class:`ToolPath` is that motion, a periodic point ``p(t)`` of one frame of the arm in the base
frame, with the orientation left free. :func:`tool_reference` turns it into a joint reference
the controllers can learn along:

1. inverse kinematics (Pinocchio's frame Jacobian, damped least squares) at ``samples`` points
   of one period, each warm-started from the last, with a null-space pull towards the start
   configuration ``q0``. The solution is then the point of the arm's self-motion nearest
   ``q0``, a function of the target alone, so the joint path closes on itself after a period
   (checked: the solution at ``t = T`` must be the one at ``t = 0``);
2. a periodic quintic spline through those solutions (:class:`~.spline.PeriodicSpline`): four
   continuous derivatives everywhere, across the period's end too, so that the network input
   ``[q_d, q'_d, q''_d]`` is smooth;
3. the joint limits, as every reference is checked (:func:`~.limits.check_limits`).

A target the frame cannot reach, and a point where the arm's position Jacobian loses rank, are
errors that say where along the path (the time and the point) and how far off. With
``orientation="hold"`` the frame also keeps its orientation at the start configuration's (six
equations per point, the rotation error as ``log3``).

Defaults that work on any arm: ``q0`` is the most manipulable of a few seeded configurations
inside the joint limits (largest ``sqrt(det(J J^T))`` of the frame's position Jacobian) from
which the whole path solves, the centre is where the frame is at ``q0``, and the path lies in
the base frame's horizontal plane, or, for an arm that moves its frame in a plane only, in that
plane (:func:`path_plane`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rbfnn.errors import ParameterError, TrajectoryError

from .limits import check_limits
from .spline import PeriodicSpline

if TYPE_CHECKING:
    from collections.abc import Callable

    from rbfnn.robots import Robot

__all__ = [
    "TOOL_PATHS",
    "ToolPath",
    "ToolReference",
    "tool_reference",
    "start_configuration",
    "start_configurations",
    "path_reference",
    "path_plane",
    "chain_length",
    "default_size",
    "frame_positions",
    "frame_rotations",
    "ORIENTATIONS",
]

#: Shapes of :class:`ToolPath`.
TOOL_PATHS = ("circle", "eight")
#: What :func:`tool_reference` does with the frame's orientation.
ORIENTATIONS = ("free", "hold")
#: Default radius of a circle and half-width of an eight, m, on an arm whose chain is long
#: enough (:func:`default_size`).
DEFAULT_RADIUS = 0.1
#: The default size's cap, as a share of the length of the chain from the base to the frame.
SIZE_SHARE = 0.15
#: IK points per period: the spline through them is within 1e-9 m of the path between them on
#: the registered arms at a 4 s period.
DEFAULT_SAMPLES = 256
#: A position Jacobian whose smallest singular value is below this share of its largest is
#: taken as singular.
SINGULAR = 1e-3
#: Largest position error an IK solution may keep, m.
IK_TOLERANCE = 1e-10


@dataclass(frozen=True)
class ToolPath:
    """A periodic path of a point in the base frame, ``p(t) = center + r (x(t) u + y(t) v)``.

    ``"circle"``: ``x = cos(2 pi t / T)``, ``y = sin(2 pi t / T)``; ``"eight"`` (Gerono's
    lemniscate): ``x = sin(2 pi t / T)``, ``y = sin(2 pi t / T) cos(2 pi t / T)``, so that
    ``size`` is the eight's half-width.

    Parameters
    ----------
    shape : {"circle", "eight"}
    center : array_like, shape (3,)
        m, in the base frame.
    size : float
        The circle's radius, the eight's half-width, m.
    period : float
        s.
    u, v : array_like, shape (3,)
        Orthonormal directions of the path's plane (default: the base's x and y).
    """

    shape: str
    center: tuple[float, float, float]
    size: float
    period: float
    u: tuple[float, float, float] = (1.0, 0.0, 0.0)
    v: tuple[float, float, float] = (0.0, 1.0, 0.0)

    def __post_init__(self) -> None:
        if self.shape not in TOOL_PATHS:
            raise ParameterError(
                f"The 'shape' parameter of ToolPath must be one of {', '.join(TOOL_PATHS)}. "
                f"Got {self.shape!r} instead."
            )
        c = np.asarray(self.center, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ParameterError(
                "The 'center' parameter of ToolPath must be 3 finite numbers X,Y,Z in metres. "
                f"Got {self.center!r} instead."
            )
        for name in ("size", "period"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ParameterError(
                    f"The {'radius' if name == 'size' else name!r} parameter of the tool path "
                    f"must be a positive number. Got {value!r} instead."
                )

    def position(self, t: ArrayLike) -> np.ndarray:
        """``p(t)``, shape (K, 3), m."""
        th = 2 * np.pi * np.atleast_1d(np.asarray(t, dtype=float)) / self.period
        if self.shape == "circle":
            x, y = np.cos(th), np.sin(th)
        else:
            x, y = np.sin(th), np.sin(th) * np.cos(th)
        u, v = np.asarray(self.u), np.asarray(self.v)
        return np.asarray(self.center) + self.size * (x[:, None] * u + y[:, None] * v)

    def params(self) -> dict[str, Any]:
        """JSON-able fields, enough to build the same path again."""
        return {
            "shape": self.shape,
            "center": [float(x) for x in self.center],
            "size": float(self.size),
            "period": float(self.period),
            "u": [float(x) for x in self.u],
            "v": [float(x) for x in self.v],
        }


class ToolReference(PeriodicSpline):
    """The joint reference of a tool path: a :class:`PeriodicSpline` through IK solutions.

    Attributes
    ----------
    path : ToolPath
    frame : str
        The frame that traces it.
    q0 : numpy.ndarray, shape (nv,)
        The start configuration (joint coordinates) the IK pulled towards.
    path_error : float
        Largest distance of the frame, driven along the spline (forward kinematics at 16
        points between each pair of IK samples), from the path, m.
    rotation : numpy.ndarray, shape (3, 3), or None
        The orientation held (``orientation="hold"``), or None where it is free.
    orientation_error : float or None
        With a held orientation, the frame's largest angle from it along the spline, rad.
    """

    path: ToolPath
    frame: str
    q0: np.ndarray
    path_error: float
    rotation: np.ndarray | None
    orientation_error: float | None

    def __repr__(self) -> str:
        return (
            f"ToolReference({self.path.shape}, frame={self.frame!r}, size={self.path.size:g} m, "
            f"period={self.period:g} s)"
        )


def _frame_id(robot: Robot, frame: str | None) -> tuple[int, str]:
    from rbfnn.robots import tool_frame

    name = tool_frame(robot) if frame is None else frame
    if not robot.model.existFrame(name):
        known = ", ".join(f.name for f in robot.model.frames[1:])
        raise ParameterError(
            f"The arm {robot.name!r} has no frame {name!r} for the tool path; its frames: {known}."
        )
    # A URDF may name a link and a joint alike (two frames of one name): the link's is the one.
    ids = [i for i, f in enumerate(robot.model.frames) if f.name == name]
    kinds = [robot.model.frames[i].type for i in ids]
    for kind in (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT):
        if kind in kinds:
            return ids[kinds.index(kind)], name
    return ids[0], name


def frame_positions(robot: Robot, angles: ArrayLike, frame: str | None = None) -> np.ndarray:
    """Positions of ``frame`` (default the tool frame) at joint coordinates ``angles``.

    Parameters
    ----------
    robot : Robot
    angles : array_like, shape (K, nv)
    frame : str, optional

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        m, in the base frame.
    """
    return _placements(robot, angles, frame)[0]


def _placements(
    robot: Robot, angles: ArrayLike, frame: str | None
) -> tuple[np.ndarray, np.ndarray]:
    """The frame's positions (K, 3) and rotations (K, 3, 3) at joint coordinates (K, nv)."""
    fid, _ = _frame_id(robot, frame)
    model, data = robot.model, robot.model.createData()
    p, R = [], []
    for c in robot.configuration(np.atleast_2d(np.asarray(angles, dtype=float))):
        pin.framesForwardKinematics(model, data, c)
        p.append(data.oMf[fid].translation.copy())
        R.append(data.oMf[fid].rotation.copy())
    return np.array(p), np.array(R)


def _pose_jacobian(
    robot: Robot, data, fid: int, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frame's position (3,), rotation (3, 3) and Jacobian (6, nv, linear then angular,
    in the base's axes) at configuration ``c``."""
    model = robot.model
    J = pin.computeFrameJacobian(model, data, c, fid, pin.LOCAL_WORLD_ALIGNED)
    pin.updateFramePlacements(model, data)
    M = data.oMf[fid]
    return M.translation.copy(), M.rotation.copy(), J


def frame_rotations(robot: Robot, angles: ArrayLike, frame: str | None = None) -> np.ndarray:
    """Rotations of ``frame`` (default the tool frame) at joint coordinates ``angles`` (K, nv):
    shape (K, 3, 3), in the base frame."""
    return _placements(robot, angles, frame)[1]


def start_configuration(robot: Robot, frame: str | None = None, **options: Any) -> np.ndarray:
    """The first of :func:`start_configurations` (same ``options``): the most manipulable,
    shape (nv,), joint coordinates."""
    return start_configurations(robot, frame, **options)[0]


def start_configurations(
    robot: Robot,
    frame: str | None = None,
    *,
    orientation: str = "free",
    candidates: int = 64,
    seed: int = 0,
) -> np.ndarray:
    """``candidates`` seeded configurations inside the joint limits, the most manipulable first.

    Each is drawn uniformly in the middle 60 % of every joint's range (``[-pi/2, pi/2]`` around
    zero for a joint without one), and they are ordered by ``sqrt(det(J J^T))`` of the frame's
    position Jacobian (its whole Jacobian with ``orientation="hold"``): far from the arm's
    singular postures first.

    Returns
    -------
    numpy.ndarray, shape (candidates, nv)
        Joint coordinates.
    """
    fid, _ = _frame_id(robot, frame)
    data = robot.model.createData()
    lo, hi = robot.angle_limits()
    bounded = np.isfinite(lo) & np.isfinite(hi)
    lo0, hi0 = np.where(bounded, lo, 0.0), np.where(bounded, hi, 0.0)
    mid = (lo0 + hi0) / 2
    half = np.minimum(np.where(bounded, 0.3 * (hi0 - lo0), np.pi / 2), np.pi / 2)
    X = np.random.default_rng(seed).uniform(mid - half, mid + half, size=(candidates, robot.nv))
    score = []
    for x in X:
        J = _pose_jacobian(robot, data, fid, robot.configuration(x))[2]
        J = J if orientation == "hold" else J[:3]
        # sqrt(det(J J^T)), or of J^T J on an arm with fewer joints than J has rows (a planar
        # 2-joint arm's J J^T is singular everywhere): the product of J's singular values.
        score.append(float(np.prod(np.linalg.svd(J, compute_uv=False))))
    return X[np.argsort(score, kind="stable")[::-1]]


def chain_length(robot: Robot, frame: str | None = None) -> float:
    """The length of the chain from the base to ``frame``: the sum of the distances between
    consecutive joint origins, and from the last to the frame, at the neutral configuration, m
    (an upper bound on the arm's reach)."""
    fid, _ = _frame_id(robot, frame)
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    points = [data.oMf[fid].translation]
    j = model.frames[fid].parentJoint
    while j > 0:
        points.append(data.oMi[j].translation)
        j = model.parents[j]
    return float(np.sum(np.linalg.norm(np.diff(np.array(points), axis=0), axis=1)))


def default_size(robot: Robot, frame: str | None = None) -> float:
    """The default radius of a circle (half-width of an eight), m: :data:`DEFAULT_RADIUS`, at
    most :data:`SIZE_SHARE` of :func:`chain_length`, so that a desktop arm's path fits its
    reach as an industrial arm's does (0.1 m on UR5 and Panda, 0.072 m on SO-101, 0.032 m on a
    0.21 m two-link arm)."""
    return min(DEFAULT_RADIUS, SIZE_SHARE * chain_length(robot, frame))


def path_plane(
    robot: Robot, q0: ArrayLike, frame: str | None = None
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The plane of a tool path's default: the base's horizontal plane, unless the frame cannot
    move in all three directions at ``q0`` (a planar arm), then the plane it moves in.

    Returns
    -------
    u, v : tuple of 3 float
        Orthonormal directions: ``(1, 0, 0)`` and ``(0, 1, 0)``, or the two leading left
        singular vectors of the frame's position Jacobian at ``q0``.
    """
    fid, _ = _frame_id(robot, frame)
    data = robot.model.createData()
    J = _pose_jacobian(robot, data, fid, robot.configuration(np.asarray(q0, dtype=float)))[2][:3]
    U, s, _ = np.linalg.svd(J)
    if len(s) == 3 and s[2] >= SINGULAR * s[0]:
        return (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    return tuple(float(x) for x in U[:, 0]), tuple(float(x) for x in U[:, 1])


#: Start configurations :func:`path_reference` tries, the most manipulable first.
START_TRIES = 8


def path_reference(
    robot: Robot,
    shape: str,
    size: float | None,
    period: float,
    *,
    frame: str | None = None,
    center: ArrayLike | None = None,
    orientation: str = "free",
    q0: ArrayLike | None = None,
    margin: float | None = None,
    accept: Callable[[ToolReference], bool] | None = None,
    starts: ArrayLike | None = None,
) -> ToolReference:
    """A circle or an eight with the defaults of ``rbfnn run``: :func:`tool_reference` from the
    given start ``q0``, or from the most manipulable of :func:`start_configurations` whose whole
    path solves (at most :data:`START_TRIES`), centred where the frame is at that start unless
    ``center`` is given, in :func:`path_plane`, of size ``size`` (m; None:
    :func:`default_size`). With a ``margin``, a start whose joint path breaks a joint limit with
    that margin (:func:`~.limits.check_limits`) gives way to the next. With ``accept`` (a test
    of the finished reference, such as a clearance check), so does a start whose reference it
    rejects; where it rejects every one that solves, the first of those is returned, for the
    caller's check to report. ``starts`` (m, nv) replaces the candidate start configurations,
    tried in their order.

    Raises
    ------
    rbfnn.errors.TrajectoryError
        The first start's error, when none of them solves the path.
    """
    if q0 is not None and np.shape(q0) != (robot.nv,):
        raise ParameterError(
            f"The start configuration of the tool path (q0, --start) must be {robot.nv} joint "
            f"coordinates for {robot.name!r}. Got {len(np.ravel(q0))} instead."
        )
    if q0 is not None:
        starts = [np.asarray(q0, dtype=float)]
    elif starts is not None:
        starts = list(np.atleast_2d(np.asarray(starts, dtype=float)))
    else:
        starts = start_configurations(robot, frame, orientation=orientation)[:START_TRIES]
    size = default_size(robot, frame) if size is None else size
    first = rejected = None
    for start in starts:
        c = center if center is not None else frame_positions(robot, start[None], frame)[0]
        u, v = path_plane(robot, start, frame)
        path = ToolPath(shape, tuple(float(x) for x in c), size, period, u=u, v=v)
        try:
            ref = tool_reference(robot, path, frame=frame, q0=start, orientation=orientation)
            if margin is not None:
                check_limits(ref, robot, margin=margin)
        except TrajectoryError as exc:
            first = first or exc
            continue
        if accept is None or accept(ref):
            return ref
        rejected = rejected or ref
    if rejected is not None:
        return rejected
    if len(starts) > 1:
        raise TrajectoryError(f"{first} (Tried from {len(starts)} start configurations.)")
    raise first


def _solve(robot, data, fid, x, target, q0, where, rotation=None) -> np.ndarray:
    """IK for one target from joint coordinates ``x``: damped least squares, with the
    null-space pull towards ``q0``; raises naming ``where`` when out of reach or singular.
    With ``rotation`` (3, 3) the frame's orientation is held at it too."""
    err = off = np.inf
    for _ in range(200):
        p, R, J6 = _pose_jacobian(robot, data, fid, robot.configuration(x))
        e = target - p
        err = off = float(np.linalg.norm(e))  # m, and with a held orientation rad too
        if rotation is None:
            J = J6[:3]
        else:  # the rotation error in the base's axes, as the angular rows of J6 are
            J = J6
            turn = pin.log3(rotation @ R.T)
            off = max(err, float(np.linalg.norm(turn)))
            e = np.concatenate([e, turn])
        s = np.linalg.svd(J, compute_uv=False)
        if s[-1] < SINGULAR * s[0]:
            raise TrajectoryError(
                f"The tool path passes a singularity of the arm {where}: the "
                f"{'position ' if rotation is None else ''}Jacobian's singular values are "
                f"{s[-1]:.2g} and {s[0]:.2g} (a ratio below {SINGULAR:g}). Move the path away "
                "from it (--center, --radius)."
            )
        pinv = np.linalg.pinv(J)
        null = np.eye(robot.nv) - pinv @ J
        step = pinv @ e + null @ (q0 - x) * 0.5
        if off < IK_TOLERANCE and np.linalg.norm(null @ (q0 - x)) < 1e-10:
            return x
        # Damped: at most 0.2 rad a step, so that a far target is approached, not jumped to.
        scale = min(1.0, 0.2 / max(float(np.max(np.abs(step))), 1e-300))
        x = x + scale * step
    if off < 1e-8:
        return x
    if rotation is None:
        raise TrajectoryError(
            f"The tool path is out of reach of the arm {where}: the closest the frame gets is "
            f"{err * 1e3:.3g} mm away. Bring the path nearer the base or make it smaller "
            "(--center, --radius)."
        )
    raise TrajectoryError(
        f"The tool path is out of reach of the arm with the frame's orientation held {where}: "
        f"the frame ends {err * 1e3:.3g} mm from the point and "
        f"{np.linalg.norm(e[3:]) * 1e3:.3g} mrad from the orientation. Bring the path nearer "
        "the base, make it smaller (--center, --radius), or leave the orientation free."
    )


def tool_reference(
    robot: Robot,
    path: ToolPath,
    *,
    frame: str | None = None,
    q0: ArrayLike | None = None,
    orientation: str = "free",
    samples: int = DEFAULT_SAMPLES,
) -> ToolReference:
    """The joint reference whose ``frame`` traces ``path`` (see the module's notes).

    Parameters
    ----------
    robot : Robot
    path : ToolPath
    frame : str, optional
        A frame of the URDF; default the tool frame (:func:`rbfnn.robots.tool_frame`).
    q0 : array_like, shape (nv,), optional
        Start configuration, joint coordinates; default :func:`start_configuration`.
    orientation : {"free", "hold"}
        Leave the frame's orientation free, or hold it at its orientation at ``q0`` along the
        whole path (six equations per point: an arm of 6 joints has no self-motion left).
    samples : int
        IK points per period.

    Returns
    -------
    ToolReference

    Raises
    ------
    rbfnn.errors.TrajectoryError
        A point out of reach, a singular point, or a joint path that does not close.
    rbfnn.errors.ParameterError
        An unknown frame, or a ``q0`` of the wrong length.
    """
    fid, name = _frame_id(robot, frame)
    if q0 is None:
        start = start_configuration(robot, name, orientation=orientation)
    else:
        start = np.asarray(q0, dtype=float)
    if start.shape != (robot.nv,) or not np.all(np.isfinite(start)):
        raise ParameterError(
            f"The start configuration of the tool path (q0, --start) must be {robot.nv} finite "
            f"joint coordinates. Got {np.shape(q0)} instead."
        )
    if orientation not in ORIENTATIONS:
        raise ParameterError(
            f"The 'orientation' parameter of the tool path must be one of "
            f"{', '.join(ORIENTATIONS)}. Got {orientation!r} instead."
        )
    data = robot.model.createData()
    rotation = None
    if orientation == "hold":
        rotation = _pose_jacobian(robot, data, fid, robot.configuration(start))[1]
    T = path.period
    t = np.arange(samples + 1) * (T / samples)
    targets = path.position(t)
    X = np.empty((samples + 1, robot.nv))
    x = start
    for k, (tk, target) in enumerate(zip(t, targets, strict=True)):
        where = f"at t = {tk:.3g} s of {T:g} s (point {np.round(target, 4).tolist()} m)"
        x = X[k] = _solve(robot, data, fid, x, target, start, where, rotation)
    gap = float(np.max(np.abs(X[-1] - X[0])))
    if gap > 1e-6:
        raise TrajectoryError(
            f"The joint path of the tool path does not close after one period: the solution at "
            f"t = {T:g} s is {gap:.3g} rad from the one at t = 0 (the arm changed posture "
            "along the way). Give another start configuration, or a smaller path."
        )
    ref = ToolReference(X[:-1], period=T)
    ref.path, ref.frame, ref.q0, ref.rotation = path, name, start, rotation
    fine = np.linspace(0.0, T, 16 * samples, endpoint=False)
    q = ref.evaluate(fine)[0]
    ref.path_error = float(
        np.max(np.linalg.norm(frame_positions(robot, q, name) - path.position(fine), axis=1))
    )
    ref.orientation_error = None
    if rotation is not None:
        turns = [pin.log3(rotation @ R.T) for R in frame_rotations(robot, q, name)]
        ref.orientation_error = float(np.max(np.linalg.norm(turns, axis=1)))
    return ref
