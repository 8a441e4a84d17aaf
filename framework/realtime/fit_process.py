"""The learning guard's fit of the loop's response, in a process of its own.

A wall-clock loop's guard (:mod:`.watch`) fits the loop's response to what the tick measured
and commanded over up to a period (:func:`rbfnn.engine.response.response_estimator`). In a
thread of the controller's process that fit holds the interpreter for milliseconds at a time,
and the tick's answers wait for it. :class:`FitProcess` runs it in a child started with
``python -m rbfnn.realtime.fit_process``, which reads pickled requests on its standard input
and writes each answer on its standard output, at a lower priority than the loop (niceness
:data:`FIT_NICENESS`). The child imports nothing of the user's program.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["FitProcess"]

#: The niceness of the fit's process.
FIT_NICENESS = 10


class _Window:
    """Rows ``k0 .. k0 + len(data) - 1`` of a record, indexed by absolute tick."""

    def __init__(self, k0: int, data: np.ndarray) -> None:
        self.k0, self.data = k0, data

    def __getitem__(self, sel: slice) -> np.ndarray:
        return self.data[sel.start - self.k0 : sel.stop - self.k0]


class _Records:
    """What :func:`rbfnn.engine.response.response_estimator` reads, from copied rows."""

    def __init__(self, qm: np.ndarray, fb: np.ndarray, ff: np.ndarray, k0: int) -> None:
        self.QM = self.Q = _Window(k0, qm)
        self.FB, self.FF = _Window(k0, fb), _Window(k0, ff)


def fit_window(robot: Robot, k0: int, k1: int, qm: np.ndarray, fb: np.ndarray, ff: np.ndarray,
               dt: float, command_delay: int, sensor_delay: int):  # fmt: skip
    """The loop's response over ticks ``[k0, k1)`` from their rows: measured positions ``qm``
    (K, nq), and the command's parts ``fb``, ``ff`` (K, nv); ``(armature, std, excited)`` or
    None (:func:`rbfnn.engine.response.response_estimator`)."""
    from ..engine.response import response_estimator

    rec = _Records(qm, fb, ff, k0)
    return response_estimator(robot, rec, None, dt, command_delay, sensor_delay, True)(k0, k1)


class FitProcess:
    """A child process that answers :func:`fit_window` requests, one at a time.

    :meth:`fit` blocks its caller (the guard's thread) until the answer comes; it returns None
    where the child is gone or failed. :meth:`close` ends the child.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._sent: int | None = None  # id of the robot the child holds
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "rbfnn.realtime.fit_process"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        )  # fmt: skip

    def fit(self, *args: Any):
        """:func:`fit_window` of ``args`` in the child; None where it has no answer."""
        with self._lock:
            # The robot goes once (a pickled model is a fifth of a megabyte, milliseconds of
            # the interpreter's time); later requests name it by None.
            robot, rest = args[0], args[1:]
            first = self._sent != id(robot)
            self._sent = id(robot)
            try:
                request = (robot if first else None, *rest)
                pickle.dump(request, self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                self._proc.stdin.flush()
                return pickle.load(self._proc.stdout)
            except (OSError, EOFError, pickle.UnpicklingError):
                return None

    def close(self) -> None:
        """End the child (its standard input closes; it exits)."""
        try:
            self._proc.stdin.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(timeout=5.0)


def _serve() -> None:
    """The child's loop: a request per pickle on stdin, its answer (or None) on stdout."""
    if hasattr(os, "setpriority"):
        try:
            os.setpriority(os.PRIO_PROCESS, 0, FIT_NICENESS)
        except OSError:  # not allowed here: the default priority
            pass
    import warnings

    from ..engine import response  # noqa: F401  (its imports before the first request)

    warnings.simplefilter("ignore")
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    robot = None  # the robot of the first request, which later ones name by None
    while True:
        try:
            args = pickle.load(stdin)
        except EOFError:
            return
        robot = args[0] if args[0] is not None else robot
        try:
            out = fit_window(robot, *args[1:])
        except Exception:  # a failed fit is no answer; the guard then makes no check
            out = None
        pickle.dump(out, stdout, protocol=pickle.HIGHEST_PROTOCOL)
        stdout.flush()


if __name__ == "__main__":
    _serve()
