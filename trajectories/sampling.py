"""Sampling the network input ``Z_d = [q_d, q'_d, q''_d]`` along a trajectory."""

from __future__ import annotations

import numpy as np
from rbfnn.errors import ParameterError

from .base import PeriodicTrajectory

__all__ = ["sample_zd"]


def sample_zd(
    traj: PeriodicTrajectory,
    *,
    dt: float | None = None,
    n_samples: int | None = None,
    periods: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``Z_d`` on a uniform time grid starting at ``t = 0``.

    Give either ``dt`` (then ``n_samples`` defaults to ``periods`` periods' worth) or
    ``n_samples`` (then ``dt`` defaults to spreading them over ``periods`` periods).

    Parameters
    ----------
    traj : PeriodicTrajectory
    dt : float, optional
        Sample spacing in s.
    n_samples : int, optional
        Number of samples.
    periods : float
        Length of the sampled stretch, in periods, when one of ``dt``/``n_samples`` is implied.

    Returns
    -------
    t : numpy.ndarray, shape (K,)
        s.
    Z : numpy.ndarray, shape (K, 3n)
        ``[q_d, q'_d, q''_d]`` (rad, rad/s, rad/s^2).
    """
    T = traj.period
    if dt is None and n_samples is None:
        n_samples = 1000
    if dt is not None and (not np.isfinite(dt) or dt <= 0):
        raise ParameterError(f"The 'dt' parameter of sample_zd must be positive. Got {dt} instead.")
    if n_samples is not None and (int(n_samples) != n_samples or n_samples < 1):
        raise ParameterError(
            f"The 'n_samples' parameter of sample_zd must be a positive integer. Got {n_samples} "
            "instead."
        )
    if dt is None:
        dt = periods * T / int(n_samples)
    if n_samples is None:
        n_samples = max(1, int(round(periods * T / dt)))
    t = np.arange(int(n_samples)) * float(dt)
    return t, traj.zd(t)
