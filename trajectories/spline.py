"""A periodic spline through waypoints (scipy's ``make_interp_spline`` with periodic ends)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rbfnn.errors import TrajectoryError

from .base import PeriodicTrajectory, _check_period, _finite_array, check_periodic

__all__ = ["PeriodicSpline"]


class PeriodicSpline(PeriodicTrajectory):
    """A closed spline through joint-space waypoints, repeated with period ``T``.

    The curve passes through ``waypoints[j]`` at ``times[j]`` and returns to ``waypoints[0]``
    at ``t = T``. With periodic end conditions the spline of degree ``k`` has ``k - 1``
    continuous derivatives everywhere, across the period boundary too; the default quintic
    (``k = 5``) makes the acceleration, and so the network input ``Z_d = [q, q', q'']``, smooth.

    Parameters
    ----------
    waypoints : array_like, shape (K, n)
        Joint coordinates, rad (or m). A last row equal to the first is dropped (the curve
        closes by itself).
    period : float
        ``T``, s.
    times : array_like, shape (K,), optional
        When each waypoint is reached, strictly increasing in ``[0, T)`` with ``times[0] =
        0``. Default: evenly spaced, ``j T / K``.
    degree : int
        Spline degree, odd, 3 or 5 (``K`` must be at least 2).

    Attributes
    ----------
    n : int
    period : float
    waypoints, times : numpy.ndarray
    """

    def __init__(
        self,
        waypoints: ArrayLike,
        period: float,
        times: ArrayLike | None = None,
        degree: int = 5,
    ) -> None:
        from scipy.interpolate import make_interp_spline

        W = _finite_array(waypoints, "waypoints", "PeriodicSpline", ndim=2)
        if W.ndim == 1:
            W = W[:, None]
        if W.ndim != 2 or W.size == 0:
            raise TrajectoryError(
                "The 'waypoints' parameter of PeriodicSpline must be a finite array of shape "
                f"(K, n). Got shape {np.shape(waypoints)} instead."
            )
        if len(W) > 1 and np.allclose(W[-1], W[0], rtol=0, atol=1e-12):
            W = W[:-1]
        if len(W) < 2:
            raise TrajectoryError(
                "The 'waypoints' parameter of PeriodicSpline needs at least 2 distinct "
                f"waypoints. Got {len(W)} instead."
            )
        if degree not in (3, 5):
            raise TrajectoryError(
                f"The 'degree' parameter of PeriodicSpline must be 3 or 5. Got {degree!r} instead."
            )
        self.period = _check_period(period)
        K = len(W)
        if times is None:
            tk = np.arange(K) * (self.period / K)
        else:
            tk = _finite_array(times, "times", "PeriodicSpline", ndim=1).ravel()
            if tk.shape != (K,):
                raise TrajectoryError(
                    f"The 'times' parameter of PeriodicSpline must have one entry per waypoint "
                    f"({K}). Got {tk.size} instead."
                )
            if tk[0] != 0 or np.any(np.diff(tk) <= 0) or tk[-1] >= self.period:
                raise TrajectoryError(
                    "The 'times' parameter of PeriodicSpline must increase strictly from 0 and "
                    f"stay below the period {self.period:g} s. Got {tk.tolist()} instead."
                )
        self.waypoints, self.times, self.degree = W.copy(), tk.copy(), int(degree)
        self.n = W.shape[1]
        x = np.append(tk, self.period)
        y = np.vstack([W, W[:1]])
        self._spline = make_interp_spline(x, y, k=self.degree, bc_type="periodic")
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        check_periodic(self)

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.mod(np.atleast_1d(np.asarray(t, dtype=float)), self.period)
        return self._spline(t), self._d1(t), self._d2(t)

    def __repr__(self) -> str:
        return (
            f"PeriodicSpline(n={self.n}, period={self.period:g}, waypoints={len(self.waypoints)}, "
            f"degree={self.degree})"
        )
