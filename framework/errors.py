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
    "SimulationInterrupted",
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


class _HoldsResult:
    """An exception that carries the partial :class:`rbfnn.Result` of the run it stopped."""

    def __init__(self, message: str, result: Any = None) -> None:
        self.result = result
        super().__init__(message)


class SimulationDiverged(_HoldsResult, RbfnnError, RuntimeError):
    """A simulation produced NaN/Inf or left its state bound.

    Parameters
    ----------
    message : str
        Names the time and the joint where the run diverged.
    result : rbfnn.Result
        The partial result up to the last finite sample, with ``status == "diverged"``.
    """


class SimulationInterrupted(_HoldsResult, KeyboardInterrupt):
    """Ctrl-C (KeyboardInterrupt) during :func:`rbfnn.simulate`, holding the ticks done so far.

    It is still a KeyboardInterrupt (code that stops on Ctrl-C stops on it), not an
    :class:`RbfnnError`.

    Parameters
    ----------
    message : str
        Names the simulated time at which the run was interrupted.
    result : rbfnn.Result
        The ticks done before the interrupt, with ``status == "interrupted"``.
    """


class ViewerError(RbfnnError, RuntimeError):
    """The Meshcat viewer could not start or be reached."""
