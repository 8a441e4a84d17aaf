"""Periodic reference trajectories and the limits they are checked against.

One period is sampled one way, at ``t_k = k T / K`` (:mod:`.sampling`); the torque held over a
control tick is :func:`~rbfnn.trajectories.sampling.hold_averaged_torques`. Sampling ``Z_d`` at
the control ticks, node placement and the PE level are in :mod:`rbfnn.nodes`.
"""

from __future__ import annotations

from .base import FunctionTrajectory, PeriodicTrajectory, check_periodic
from .checked import CheckedReference, checked_reference
from .fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD, FourierTrajectory, conditioned_center
from .limits import DEFAULT_ACCELERATION_LIMIT, check_limits, joint_limits, limit_usage
from .quasiperiodic import QuasiPeriodicTrajectory, incommensurate_frequencies
from .sampling import hold_averaged_torques, period_times, reference_torques, sample_period
from .sinusoid import Sinusoid, paper_trajectory
from .spline import PeriodicSpline
from .toolpath import ToolPath, ToolReference, tool_reference

__all__ = [
    "PeriodicTrajectory",
    "FunctionTrajectory",
    "check_periodic",
    "Sinusoid",
    "paper_trajectory",
    "FourierTrajectory",
    "conditioned_center",
    "CheckedReference",
    "checked_reference",
    "DEFAULT_PERIOD",
    "DEFAULT_HARMONICS",
    "PeriodicSpline",
    "ToolPath",
    "ToolReference",
    "tool_reference",
    "QuasiPeriodicTrajectory",
    "incommensurate_frequencies",
    "check_limits",
    "limit_usage",
    "joint_limits",
    "DEFAULT_ACCELERATION_LIMIT",
    "period_times",
    "sample_period",
    "reference_torques",
    "hold_averaged_torques",
]
