"""Waypoint cycles from a small file: joint waypoints, or points of the tool.

A CSV whose header is, after an optional ``t`` column:

- the arm's joint names (one column per velocity DOF, any order): joint waypoints, rad (m on
  a prismatic joint); the reference is the closed :class:`~.spline.PeriodicSpline` through
  them;
- ``x,y,z``: points of a frame of the arm in the base frame, m; the path is the closed
  periodic quintic spline through them in Cartesian space (:class:`PointPath`), and the joint
  reference follows it by inverse kinematics (:func:`~.toolpath.tool_reference`), as a circle's
  does.

When each waypoint is reached: the ``t`` column (s, from 0, increasing, below the period), or
a speed (``--speed``: rad/s along the joint path, m/s along the tool's), which spaces the
times by the straight-line distance between consecutive waypoints (and back to the first) and
sets the period; or, with neither, evenly over ``--period``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rbfnn.errors import ParameterError, TrajectoryError

from .csvfile import read_header, read_numbers
from .spline import PeriodicSpline

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from .base import PeriodicTrajectory

__all__ = ["PointPath", "read_waypoints", "waypoint_times", "waypoint_reference"]

#: The header of tool points.
TOOL_COLUMNS = ["x", "y", "z"]


class PointPath:
    """A closed periodic quintic spline through points of the base frame, for
    :func:`~.toolpath.tool_reference`.

    Parameters
    ----------
    points : array_like, shape (K, 3)
        m.
    period : float
        s.
    times : array_like, shape (K,), optional
        When each point is reached (default evenly spaced).
    """

    shape = "path"

    def __init__(self, points: ArrayLike, period: float, times: ArrayLike | None = None) -> None:
        self._spline = PeriodicSpline(points, period, times)
        self.points = self._spline.waypoints
        self.times = self._spline.times
        self.period = self._spline.period
        self.center = tuple(float(x) for x in self.points.mean(axis=0))
        self.size = float(np.max(np.linalg.norm(self.points - self.center, axis=1)))

    def position(self, t: ArrayLike) -> np.ndarray:
        """``p(t)``, shape (K, 3), m."""
        return self._spline.evaluate(t)[0]

    def params(self) -> dict[str, Any]:
        """JSON-able fields."""
        return {"shape": self.shape, "points": self.points.tolist(), "times": self.times.tolist(),
                "period": self.period}  # fmt: skip


def read_waypoints(path: str | Path, robot: Robot) -> tuple[str, np.ndarray, np.ndarray | None]:
    """The waypoints of a CSV file: ``("joint" or "tool", points (K, nv or 3), times or None)``.

    Raises
    ------
    rbfnn.errors.ParameterError
        A missing file, a header that is neither the arm's joints nor ``x,y,z``, a value that
        is not a finite number, or fewer than 2 waypoints.
    """
    p = Path(path)
    header, rows = read_header(p, "waypoints for --trajectory path")
    names = robot.velocity_joint_names
    timed = header[:1] == ["t"]
    columns = header[1:] if timed else header
    if columns == TOOL_COLUMNS:
        kind = "tool"
    elif sorted(columns) == sorted(names) and len(columns) == len(names):
        kind = "joint"
    else:
        raise ParameterError(
            f"{p}: the header must be an optional 't', then either x,y,z (tool points, m) or "
            f"the arm's joints ({', '.join(names)}) in any order. Got {','.join(header)}."
        )
    data = read_numbers(p, rows, len(header), least=2)
    times = data[:, 0] if timed else None
    points = data[:, 1:] if timed else data
    if kind == "joint":
        points = points[:, [columns.index(n) for n in names]]
    return kind, points, times


def waypoint_times(
    points: np.ndarray, speed: float | None, period: float
) -> tuple[np.ndarray | None, float]:
    """Times from a speed (see the module's notes), and the period they make; without a speed,
    ``(None, period)``."""
    if speed is None:
        return None, period
    closed = np.vstack([points, points[:1]])
    legs = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    if np.any(legs == 0):
        raise TrajectoryError("Two consecutive waypoints are the same point; remove one.")
    times = np.concatenate([[0.0], np.cumsum(legs)[:-1]]) / speed
    return times, float(np.sum(legs) / speed)


def waypoint_reference(
    robot: Robot,
    path: str | Path,
    *,
    period: float,
    speed: float | None = None,
    frame: str | None = None,
) -> PeriodicTrajectory:
    """The reference of a waypoint file (see the module's notes).

    Parameters
    ----------
    robot : Robot
    path : str or path-like
        The CSV.
    period : float
        s, used when the file has no ``t`` column and no ``speed`` is given, or with its ``t``.
    speed : float, optional
        rad/s along joint waypoints, m/s along tool points.
    frame : str, optional
        The frame tool points are for (default the arm's tool frame).
    """
    from .toolpath import tool_reference

    kind, points, times = read_waypoints(path, robot)
    if times is not None and speed is not None:
        raise ParameterError(f"{path}: has a 't' column and a speed was given; give one of them.")
    if times is None:
        times, period = waypoint_times(points, speed, period)
    if kind == "joint":
        return PeriodicSpline(points, period, times)
    return tool_reference(robot, PointPath(points, period, times), frame=frame)
