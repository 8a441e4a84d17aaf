"""The exceptions rbfnn raises on bad input and failed runs.

Every error names what it is about (a file, an element, a parameter), what was found and what was
expected, so that the command-line interface can print it as one line. All of them derive from
:class:`RbfnnError`; catching that one class catches every documented failure of the framework.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "RbfnnError",
    "URDFError",
    "TrajectoryError",
    "ParameterError",
    "SimulationDiverged",
    "ViewerError",
]


class RbfnnError(Exception):
    """Base class of every documented error of rbfnn."""


class URDFError(RbfnnError, ValueError):
    """A URDF file is missing, malformed, or describes a model rbfnn cannot control.

    Parameters
    ----------
    path : str
        The file (or directory) the problem is about.
    message : str
        What was found and what was expected.
    element : str, optional
        The URDF element at fault, e.g. ``"joint 'elbow'"``.
    """

    def __init__(self, path: Any, message: str, element: str | None = None) -> None:
        self.path = str(path)
        self.element = element
        where = f"{self.path}: {element}: " if element else f"{self.path}: "
        super().__init__(where + message)


class TrajectoryError(RbfnnError, ValueError):
    """A reference trajectory is not periodic, leaves the robot's limits, or has bad shape."""


class ParameterError(RbfnnError, ValueError):
    """A parameter has the wrong value, type or shape.

    The message follows one shape:
    ``"The 'K2' parameter of RBFNN must be positive. Got [-1, 3] instead."``
    """


class SimulationDiverged(RbfnnError, RuntimeError):
    """A simulation produced NaN/Inf or left its state bound.

    Parameters
    ----------
    message : str
        Names the time and the joint where the run diverged.
    result : rbfnn.Result
        The partial result up to the last finite sample, with ``status == "diverged"``.
    """

    def __init__(self, message: str, result: Any = None) -> None:
        self.result = result
        super().__init__(message)


class ViewerError(RbfnnError, RuntimeError):
    """The Meshcat viewer could not start or be reached."""
