"""Periodic reference trajectories and the limits they are checked against.

Sampling ``Z_d``, node placement and the PE level are in :mod:`rbfnn.nodes`.
"""

from __future__ import annotations

from .base import FunctionTrajectory, PeriodicTrajectory, check_periodic
from .fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD, FourierTrajectory, conditioned_center
from .limits import DEFAULT_ACCELERATION_LIMIT, check_limits, joint_limits, limit_usage
from .quasiperiodic import QuasiPeriodicTrajectory, incommensurate_frequencies
from .sinusoid import Sinusoid, paper_trajectory
from .spline import PeriodicSpline

__all__ = [
    "PeriodicTrajectory",
    "FunctionTrajectory",
    "check_periodic",
    "Sinusoid",
    "paper_trajectory",
    "FourierTrajectory",
    "conditioned_center",
    "DEFAULT_PERIOD",
    "DEFAULT_HARMONICS",
    "PeriodicSpline",
    "QuasiPeriodicTrajectory",
    "incommensurate_frequencies",
    "check_limits",
    "limit_usage",
    "joint_limits",
    "DEFAULT_ACCELERATION_LIMIT",
]
