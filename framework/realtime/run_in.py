"""The run-in: from an arm at rest onto a periodic reference at a given phase, smoothly.

A controller that resumes from a checkpoint (``rbfnn control --resume``) finds the arm at rest,
while the reference it resumes moves at its phase. Started there at once, the arm's first
period is a start-up transient: on UR5 it is ten times the error of the period the checkpoint
closed, and the learning that runs through it undoes part of what the checkpoint kept.

The run-in instead brings the reference up to speed. Its phase runs ``p(tau) = phase - T/2 +
integral_0^tau s(u / T) du`` over ``0 <= tau <= T``, with ``s`` the quintic smoothstep (0 to 1,
with zero slope and curvature at both ends), so that it starts at rest at ``phase - T/2`` and
ends on the reference, at ``phase`` with the reference's own velocity and acceleration:

    q_r = q_d(p) + (1 - s(tau / T)) delta,
    v_r = s v_d(p) - s' delta / T,
    a_r = s' v_d(p) / T + s^2 a_d(p) - s'' delta / T^2,

where ``delta`` is the arm's offset at the start from ``q_d(phase - T/2)`` (zero on an arm
spawned there). Its length ``T`` follows from the reference: the speed-up may ask no more
acceleration of a joint than the reference itself does (``max s' = 15/8``), so ``T = 15/8 max_i
(max |v_d,i| / max |a_d,i|)``, and the offset may be crossed at no more than the reference's
peak speed, so ``T >= 15/8 max_i (|delta_i| / max |v_d,i|)``.

Over the run-in the torque is the controller's own feedback with its learning frozen, and the
model's feedforward (RNEA) of the run-in's reference: what the controller learned is for the
periodic reference, not for its slowed start. The run-in's ticks are not counted in the
periods, nor in the run's duration, nor kept in its result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["RunIn", "run_in"]

#: The quintic smoothstep's largest slope.
PEAK_SLOPE = 15.0 / 8.0


@dataclass
class RunIn:
    """A run-in's reference, tick by tick.

    Attributes
    ----------
    q : numpy.ndarray, shape (n, nq)
        Configurations.
    v, a : numpy.ndarray, shape (n, nv)
        rad/s and rad/s^2 (m/s, m/s^2 on a prismatic joint).
    ff : numpy.ndarray, shape (n, nv)
        The model's inverse dynamics of that reference, N m (N).
    phase : numpy.ndarray, shape (n,)
        The reference's phase at each tick, s.
    duration : float
        ``n * dt``, s: where the reference proper starts.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    ff: np.ndarray
    phase: np.ndarray
    duration: float

    @property
    def start(self) -> np.ndarray:
        """The configuration it starts from at rest, shape (nq,)."""
        return self.q[0]


def _smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``s(x)``, its integral from 0, ``s'(x)`` and ``s''(x)`` of the quintic smoothstep."""
    s = x**3 * (10 - 15 * x + 6 * x**2)
    integral = x**4 * (2.5 - 3 * x + x**2)
    ds = 30 * x**2 * (1 - x) ** 2
    dds = 60 * x * (1 - x) * (1 - 2 * x)
    return s, integral, ds, dds


def run_in_duration(
    trajectory: PeriodicTrajectory, offset: np.ndarray | None = None, *, samples: int = 512
) -> float:
    """The run-in's length by the rule of the module notes, s.

    Parameters
    ----------
    trajectory : PeriodicTrajectory
    offset : numpy.ndarray, shape (nv,), optional
        The arm's offset from the run-in's first configuration.
    samples : int
        Samples of the reference's period for its peak speed and acceleration.
    """
    span = trajectory.period if trajectory.repeats else trajectory.window
    _, v, a = trajectory.evaluate(np.linspace(0.0, span, samples, endpoint=False))
    vmax, amax = np.abs(v).max(axis=0), np.abs(a).max(axis=0)
    moving = (vmax > 1e-9) & (amax > 1e-9)
    T = PEAK_SLOPE * float(np.max(vmax[moving] / amax[moving])) if moving.any() else 1.0
    if offset is not None:
        d = np.abs(np.asarray(offset, dtype=float))
        speed = np.maximum(vmax, 1e-9)
        T = max(T, PEAK_SLOPE * float(np.max(d / speed)))
    return T


def run_in(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    phase: float,
    dt: float,
    q_start: np.ndarray | None = None,
) -> RunIn:
    """The run-in onto ``trajectory`` at ``phase`` s (module notes).

    Parameters
    ----------
    robot : Robot
        The controller's model (its RNEA is the run-in's feedforward).
    trajectory : PeriodicTrajectory
    phase : float
        The reference's time where the run-in ends, s.
    dt : float
        Control period, s.
    q_start : numpy.ndarray, shape (nq,), optional
        Where the arm stands; None: at the run-in's own start, ``q_d(phase - T/2)``.
    """
    T0 = run_in_duration(trajectory)
    offset = None
    if q_start is not None:
        q0 = robot.configuration(trajectory.evaluate([phase - T0 / 2])[0])[0]
        offset = robot.difference(q0, np.asarray(q_start, dtype=float))
    T = run_in_duration(trajectory, offset)
    n = max(1, int(np.ceil(T / dt)))
    T = n * dt
    x = np.arange(n) * dt / T
    s, integral, ds, dds = _smoothstep(x)
    p = phase - T / 2 + T * integral
    qd, vd, ad = trajectory.evaluate(p)
    q = robot.configuration(qd)
    delta = np.zeros(robot.nv)
    if q_start is not None:
        delta = robot.difference(q[0], np.asarray(q_start, dtype=float))
    w = (1.0 - s)[:, None]
    q = np.array([pin.integrate(robot.model, qi, wi * delta) for qi, wi in zip(q, w, strict=True)])
    v = s[:, None] * vd - ds[:, None] * delta / T
    a = ds[:, None] * vd / T + (s**2)[:, None] * ad - dds[:, None] * delta / T**2
    model, data = robot.model, robot.model.createData()
    ff = np.array([pin.rnea(model, data, qi, vi, ai) for qi, vi, ai in zip(q, v, a, strict=True)])
    return RunIn(q, v, a, ff, p, float(T))
