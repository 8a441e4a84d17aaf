"""rbfnn: adaptive feedforward RBF neural-network control for robot arms loaded from URDF.

The paper's controller (RBFNN-O: Gaussian nodes placed by K-means along the periodic desired
trajectory, weights adapted online with a switching delta-modification) beside the usual
baselines, on any fixed-base arm Pinocchio can load.

>>> import rbfnn
>>> robot = rbfnn.robots.load("paper_2dof")
>>> traj = rbfnn.trajectories.paper_trajectory()
>>> res = rbfnn.simulate(robot, "rbfnn-o", traj, duration=20.0, control_dt=0.01)

``import rbfnn`` imports Pinocchio and NumPy only; plotting and the viewer load on first use.
"""

from __future__ import annotations

from . import robots, trajectories
from .batch import simulate_batch
from .controllers import (
    CONTROLLERS,
    ILC,
    MBFF,
    PID,
    RBFNN,
    ComputedTorque,
    Controller,
    FrozenRBFNN,
    Knowledge,
    PDController,
    SlotineLi,
    Supervisor,
    make_controller,
)
from .engine import Actuation, Sensing
from .errors import (
    ParameterError,
    RbfnnError,
    SimulationDiverged,
    SimulationInterrupted,
    TrajectoryError,
    URDFError,
    ViewerError,
)
from .metrics import compute_metrics
from .rbf import GaussianRBF
from .result import Result
from .robots import Robot
from .simulator import Plant, simulate

__version__ = "0.1.0"  # the one place: pyproject.toml reads it (tool.setuptools.dynamic)

__all__ = [
    "robots",
    "trajectories",
    "Robot",
    "Plant",
    "Sensing",
    "Actuation",
    "simulate",
    "simulate_batch",
    "Result",
    "GaussianRBF",
    "Controller",
    "PDController",
    "PID",
    "MBFF",
    "ComputedTorque",
    "RBFNN",
    "FrozenRBFNN",
    "Knowledge",
    "SlotineLi",
    "Supervisor",
    "ILC",
    "CONTROLLERS",
    "make_controller",
    "compute_metrics",
    "RbfnnError",
    "URDFError",
    "TrajectoryError",
    "ParameterError",
    "SimulationDiverged",
    "SimulationInterrupted",
    "ViewerError",
]
