"""Periodic reference trajectories, sampling of ``Z_d``, and hidden-node placement."""

from __future__ import annotations

from .base import FunctionTrajectory, PeriodicTrajectory, check_periodic
from .nodes import kmeans_centers, lattice_centers, lattice_levels_for, lattice_size
from .sampling import sample_zd
from .sinusoid import Sinusoid, paper_trajectory

__all__ = [
    "PeriodicTrajectory",
    "FunctionTrajectory",
    "check_periodic",
    "Sinusoid",
    "paper_trajectory",
    "sample_zd",
    "kmeans_centers",
    "lattice_centers",
    "lattice_levels_for",
    "lattice_size",
]
