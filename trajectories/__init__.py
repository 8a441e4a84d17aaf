"""Periodic reference trajectories, sampling of ``Z_d``, node placement, limits and PE level."""

from __future__ import annotations

from .base import FunctionTrajectory, PeriodicTrajectory, check_periodic
from .fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD, FourierTrajectory, conditioned_center
from .limits import DEFAULT_ACCELERATION_LIMIT, check_limits, joint_limits, limit_usage
from .nodes import kmeans_centers, lattice_centers, lattice_levels_for, lattice_size
from .pe import (
    NodeReport,
    comparable_lattice,
    fill_distance,
    node_report,
    pe_level,
    pe_matrix,
    separation_distance,
)
from .sampling import sample_zd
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
    "check_limits",
    "limit_usage",
    "joint_limits",
    "DEFAULT_ACCELERATION_LIMIT",
    "sample_zd",
    "kmeans_centers",
    "lattice_centers",
    "lattice_levels_for",
    "lattice_size",
    "pe_matrix",
    "pe_level",
    "fill_distance",
    "separation_distance",
    "comparable_lattice",
    "NodeReport",
    "node_report",
]
