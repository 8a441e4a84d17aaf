"""A supervisor between a controller and the arm: limits, and a safe law on a breach.

It wraps any controller (as the sensing and actuation chains wrap the plant) and is itself a
controller, so the same object runs in :func:`rbfnn.simulate`, ``rbfnn run --supervise`` and on
the wall clock (:class:`rbfnn.realtime.Driver`). The learning guard stays inside the controller
(:mod:`.guard`); the supervisor is the outer layer, for whatever the guard does not catch.

Each tick it checks what the controller measures (never the true state) against:

- **velocity**: ``|q'_i|`` above the URDF's velocity limit;
- **position**: the point where the safe law would stop the joint, ``q_i + q'_i / a_i``, past
  the URDF's position limits (``a_i = K2_i / max_t M_ii(q_d(t))``, the safe law's decay rate:
  its stopping distance from speed ``q'_i`` is ``|q'_i| / a_i``). A continuous joint has none;
- **tracking error**: ``|e_i|`` above ``E_i``, half of the room the reference leaves the
  joint: ``min_t`` of the distance from ``q_d,i(t)`` to the nearer limit less the reference's
  own stopping distance ``|q'_d,i(t)| / a_i`` (a joint without limits: ``pi / 2``). Within
  ``E_i`` of a reference that keeps that room, the arm's stop point stays within the limits.
  ``E_i`` is never below :data:`FEEDBACK_MARGIN` times the error the controller's feedback
  alone makes on the reference, ``max_t |tau_d,i(t)| / (K1_i K2_i)`` (``tau_d`` the model's
  inverse dynamics along it): a learning controller starts as that feedback, and a bound
  below its error would trip every run in its first second. The position check above keeps
  the limits where that error is more than the room. The bound follows the controller's gains
  when its learning guard retunes them.

A reference whose own stop points leave the limits, or whose speed exceeds the velocity limit,
would trip these at once: :meth:`Supervisor.setup` refuses it, naming the joint and the time.
A torque beyond its limit is saturated by the loop, as in any run; it is not a breach.

On a breach it switches to the safe law, PD holding the measured position where it tripped
with gravity compensated by the model (``tau = g(q) + K2 (K1 (q_hold - q) - q')`` with the
controller's own ``K1``, ``K2``), says which limit and when, and stays there until it is set up
again. Learning stops with it, and the controller's learned state goes back to the one the last
complete period within the bound ended with (:attr:`Supervisor.kept_`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from .base import Controller

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["Supervisor", "Trip", "error_bound", "supervisor_bounds"]

#: ``E_i`` is at least this many times the feedback's own error on the reference.
FEEDBACK_MARGIN = 3.0
#: Reference samples per period for the bounds.
SAMPLES = 256


@dataclass(frozen=True)
class Trip:
    """One breach: when (``t``, s; ``tick``), on which joint, which limit, the value and its
    bound (rad, rad/s, m, m/s)."""

    t: float
    tick: int
    joint: str
    limit: str
    value: float
    bound: float

    def describe(self) -> str:
        what = {"velocity": "speed", "position": "stop point", "error": "tracking error"}
        return (f"t = {self.t:.3f} s, {self.joint}: {what[self.limit]} {self.value:.4g} past "
                f"its bound {self.bound:.4g} ({self.limit} limit); safe law on, learning "
                "stopped")  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def supervisor_bounds(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    rate: np.ndarray,
    *,
    samples: int = SAMPLES,
    stiffness: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The bounds of the module notes: ``lower``, ``upper`` (position, with ``-inf``/``inf``
    where none), ``velocity`` (``inf`` where none), ``room`` (half the room the reference
    leaves, or ``pi / 2``), ``torque`` (``max_t |tau_d,i(t)|``, N m) and ``error`` (``E_i``),
    shape (nv,) each.

    ``stiffness`` is the feedback's ``K1 K2`` (nv,), N m/rad; None: ``E_i`` is ``room``.

    Raises
    ------
    rbfnn.errors.ParameterError
        A reference whose stop point leaves a joint's limits, or whose speed exceeds its
        velocity limit (the joint and the time are named).
    """
    from rbfnn.trajectories.sampling import reference_torques, sample_period

    q, v, _ = sample_period(trajectory, samples)
    t = np.arange(samples) * trajectory.period / samples if trajectory.repeats else None
    lo, hi = robot.angle_limits()
    lo = np.where(robot.continuous, -np.inf, lo)
    hi = np.where(robot.continuous, np.inf, hi)
    vmax = np.asarray(robot.velocity_limit, dtype=float)
    vmax = np.where(np.isfinite(vmax) & (vmax > 0), vmax, np.inf)
    stop = np.abs(v) / rate
    names = [robot.velocity_joint(i) for i in range(robot.nv)]

    def when(k: int) -> str:
        return "" if t is None else f" at t = {t[k]:.3g} s"

    over_v = np.abs(v) - vmax
    if np.any(over_v > 0):
        k, i = np.unravel_index(int(np.argmax(over_v)), over_v.shape)
        raise ParameterError(
            f"The reference would trip the supervisor: joint '{names[i]}' moves at "
            f"{abs(v[k, i]):.4g}{when(k)}, above its velocity limit {vmax[i]:.4g}."
        )
    room = np.minimum(q - stop - lo, hi - (q + stop))
    if np.any(room <= 0):
        k, i = np.unravel_index(int(np.argmin(room)), room.shape)
        raise ParameterError(
            f"The reference would trip the supervisor: joint '{names[i]}'{when(k)} at "
            f"{q[k, i]:.4g} moving {v[k, i]:.4g} cannot be stopped within [{lo[i]:.4g}, "
            f"{hi[i]:.4g}] (stopping distance {stop[k, i]:.3g} at the safe law's rate "
            f"{rate[i]:.3g} 1/s). Shrink the reference or give it more room."
        )
    least = room.min(axis=0)
    half = np.where(np.isfinite(least), 0.5 * least, math.pi / 2)
    torque = np.abs(reference_torques(robot, trajectory, samples)).max(axis=0)
    out = {"lower": lo, "upper": hi, "velocity": vmax, "room": half, "torque": torque}
    out["error"] = error_bound(out, stiffness)
    return out


def error_bound(bounds: dict[str, np.ndarray], stiffness: np.ndarray | None) -> np.ndarray:
    """``E_i`` (nv,) of :func:`supervisor_bounds`' ``room`` and ``torque`` under the feedback
    stiffness ``K1 K2`` (None: the room alone)."""
    if stiffness is None:
        return bounds["room"].copy()
    feedback = bounds["torque"] / np.maximum(np.asarray(stiffness, dtype=float), 1e-300)
    return np.maximum(bounds["room"], FEEDBACK_MARGIN * feedback)


class Supervisor(Controller):
    """A controller under supervision (see the module notes).

    Parameters
    ----------
    controller : Controller
        The supervised controller (a PD-family one: its ``K1_``, ``K2_`` make the safe law).
    error_bound : float, array_like of shape (nv,), or "auto"
        ``E_i``, rad (m); ``"auto"``: the rule of the module notes.

    Attributes
    ----------
    tripped_ : Trip or None
    trips_ : list of Trip
    kept_ : dict
        The controller's learned state at the end of the last complete period within the bound.
    """

    name = "supervised"

    def __init__(self, controller: Controller, *, error_bound: Any = "auto") -> None:
        if not isinstance(controller, Controller):
            raise ParameterError(
                f"The 'controller' parameter of Supervisor must be a Controller. Got "
                f"{type(controller).__name__} instead."
            )
        if isinstance(controller, Supervisor):
            raise ParameterError("Supervisor: the controller is already supervised.")
        self.inner = controller
        self.error_bound = error_bound

    # What the engine and the learning guard read go to the supervised controller.
    @property
    def learns(self) -> bool:
        return bool(getattr(self.inner, "learns", False))

    def setup(self, robot, trajectory, dt, *, lag=None, friction=None) -> Supervisor:
        self.inner.setup(robot, trajectory, dt, lag=lag, friction=friction)
        return super().setup(robot, trajectory, dt, lag=lag, friction=friction)

    def _setup(self, robot: Robot, trajectory: PeriodicTrajectory, dt: float) -> None:
        from ..defaults import peak_inertia

        inner = self.inner
        if not hasattr(inner, "K2_"):
            raise ParameterError(
                f"Supervisor needs a controller with feedback gains K1, K2 (the PD family) for "
                f"its safe law. Got {type(inner).__name__} instead."
            )
        self.K1_ = np.asarray(inner.K1_, dtype=float)
        self.K2_ = np.asarray(inner.K2_, dtype=float)
        self.rate_ = self.K2_ / np.maximum(peak_inertia(robot, trajectory), 1e-300)
        self.bounds_ = supervisor_bounds(robot, trajectory, self.rate_,
                                         stiffness=self.K1_ * self.K2_)  # fmt: skip
        self._auto = isinstance(self.error_bound, str) and self.error_bound == "auto"
        self._gains = inner.K2_  # the gains the error bound was made for
        if not self._auto:
            from ..validation import as_gain

            self.bounds_["error"] = as_gain(self.error_bound, "error_bound", "Supervisor",
                                            robot.nv)  # fmt: skip
        span = trajectory.period if trajectory.repeats else trajectory.window
        self.period_ticks_ = max(1, int(round(span / dt)))
        self.names_ = [robot.velocity_joint(i) for i in range(robot.nv)]
        self.trips_: list[Trip] = []

    def reset(self) -> None:
        self.tripped_: Trip | None = None
        self.k_ = 0
        self.hold_: np.ndarray | None = None
        self.kept_ = self.inner.state()

    def features(self, t, q_d, v_d, a_d):
        return self.inner.features(t, q_d, v_d, a_d)

    def state(self) -> dict[str, np.ndarray]:
        return self.inner.state()

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.inner.set_state(state)

    def snapshot(self) -> dict[str, np.ndarray]:
        return self.inner.snapshot()

    def step(self, e, de, q, v, feat):
        k = self.k_
        self.k_ = k + 1
        if self.tripped_ is not None:
            return self._safe(q, v)
        trip = self._check(k, e, q, v)
        if trip is not None:
            self.tripped_ = trip
            self.trips_.append(trip)
            self.hold_ = np.array(q, dtype=float)
            self.inner.set_state(self.kept_)  # what the last good period ended with
            return self._safe(q, v)
        out = self.inner.step(e, de, q, v, feat)
        if (k + 1) % self.period_ticks_ == 0:
            self.kept_ = self.inner.state()
        return out

    def _check(self, k: int, e, q, v) -> Trip | None:
        robot, b = self.robot_, self.bounds_
        inner = self.inner
        if inner.K2_ is not self._gains:  # the learning guard retuned them (new arrays)
            self._gains = inner.K2_
            if self._auto:
                b["error"] = error_bound(b, np.asarray(inner.K1_) * np.asarray(inner.K2_))
        x = robot.angles(np.asarray(q)[None])[0]
        speed = np.abs(v)
        checks = (
            ("velocity", speed, b["velocity"]),
            ("error", np.abs(e), b["error"]),
        )
        for limit, value, bound in checks:
            over = value - bound
            if np.any(over > 0):
                i = int(np.argmax(over))
                return Trip(k * self.dt_, k, self.names_[i], limit, float(value[i]),
                            float(bound[i]))  # fmt: skip
        stop_at = x + np.asarray(v) / self.rate_
        below, above = b["lower"] - stop_at, stop_at - b["upper"]
        over = np.maximum(below, above)
        if np.any(over > 0):
            i = int(np.argmax(over))
            bound = b["lower"][i] if below[i] > 0 else b["upper"][i]
            return Trip(k * self.dt_, k, self.names_[i], "position", float(stop_at[i]),
                        float(bound))  # fmt: skip
        return None

    def _safe(self, q, v):
        """PD holding where it tripped, with the model's gravity."""
        robot = self.robot_
        e = robot.difference(q, self.hold_)
        fb = self.K2_ * (self.K1_ * e - np.asarray(v))
        return fb, robot.gravity(q)

    def summary(self) -> dict[str, Any]:
        """JSON-able: the bounds and every trip (``Result.meta["supervisor"]``)."""
        b = self.bounds_
        return {
            "error_bound": b["error"].tolist(),
            "rate": self.rate_.tolist(),
            "trips": [tr.to_dict() for tr in self.trips_],
        }

    def params(self) -> dict[str, Any]:
        out = self.inner.params()
        out["supervised"] = True
        return out
