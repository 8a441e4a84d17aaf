"""The reference the speed benchmarks track on any arm."""

from __future__ import annotations

import numpy as np

from rbfnn.trajectories import Sinusoid

__all__ = ["reference_for"]


def reference_for(robot, seed: int = 0):
    """A periodic reference inside the arm's limits (a 1 rad/s sinusoid about mid-range)."""
    lo, hi = robot.angle_limits()
    bounded = np.isfinite(lo) & np.isfinite(hi)  # continuous joints have no limits
    lo, hi = np.where(bounded, lo, 0.0), np.where(bounded, hi, 0.0)
    mid = (lo + hi) / 2
    half = np.where(bounded, (hi - lo) / 2, np.pi)
    rng = np.random.default_rng(seed)
    return Sinusoid(
        amplitude=np.minimum(0.3, 0.5 * half),
        omega=1.0,
        phase=rng.uniform(0, 2 * np.pi, robot.nv),
        offset=mid,
    )
