"""``simulate_batch``: B independent runs stepped in lockstep (an entry to :mod:`rbfnn.engine`).

The plants of all runs are integrated together: one ``pin.abaInParallel`` call over a
``pin.ModelPool`` per RK4 stage, and one NumPy operation per arithmetic step on (B, n) arrays,
so the Python overhead of a tick is paid once for the whole batch. Each run keeps its own
controller; the runs may differ in controller type, gains, nodes, widths, seeds, reference and
plant. The engine is :func:`rbfnn.simulate`'s, with the batch's plant step and controller
kernel, so every run of a batch reproduces its sequential simulation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import Controller
from .deprecation import DEPRECATED
from .engine import Actuation, Plant, Sensing, check_run, execute
from .engine.checks import OPTIONS
from .result import Result

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["simulate_batch"]


def simulate_batch(
    robot: Robot,
    controllers: Sequence[Controller | str],
    trajectory: PeriodicTrajectory | Sequence[PeriodicTrajectory],
    duration: float,
    *,
    control_dt: float = 1e-3,
    substeps: int = 1,
    integrator: str = "rk4",
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    plants: Sequence[Plant] | None = None,
    velocity_bound: float = 1e3,
    record_state_every: float | None = None,
    callback: Callable[[float, np.ndarray, np.ndarray], Any] | None = None,
    callback_dt: float = 0.01,
    threads: int = 1,
    torque_limit: bool | np.ndarray = False,
    progress: bool | str | Callable[[float], Any] = False,
    on_divergence: str = "raise",
    setup: bool = True,
    chunk: int = 4096,
    sensing: Sensing | Sequence[Sensing | None] | None = None,
    actuation: Actuation | Sequence[Actuation | None] | None = None,
    callback_every: int = DEPRECATED,
) -> list[Result]:
    """Simulate B runs in lockstep; the batched form of :func:`rbfnn.simulate`.

    Parameters
    ----------
    robot : Robot
        The arm shared by all runs.
    controllers : sequence of Controller or str, length B
        One controller per run (distinct instances).
    trajectory : PeriodicTrajectory or sequence of B
        One reference for all runs, or one per run.
    duration, control_dt, substeps, integrator, velocity_bound, record_state_every, chunk
        As in :func:`rbfnn.simulate` (times in seconds).
    q0, v0 : numpy.ndarray, shape (nq,) / (nv,) or (B, nq) / (B, nv), optional
        Initial states; default each run's reference at ``t = 0``.
    plants : sequence of Plant, length B, optional
        Per-run plants (friction may differ; runs whose plant robot differs from the first are
        integrated by per-run ABA calls). Default: ``robot`` for all.
    callback : callable, optional
        ``callback(t, Q, Q_des)`` every ``callback_dt``, with the B runs' configurations, each
        (B, nq). If it raises, it is disabled with a warning.
    callback_dt : float
        Seconds of simulated time between callbacks, as in :func:`rbfnn.simulate`.
    threads : int
        Threads of ``pin.abaInParallel``.
    torque_limit : bool or array_like of shape (nv,)
        Saturate every run's applied torque, as in :func:`rbfnn.simulate` (at the URDF's
        effort limits of each run's plant when True).
    progress : bool, str or callable
        As in :func:`rbfnn.simulate`.
    on_divergence : {"raise", "return"}
        A run that diverges stops being recorded at its first bad tick (``status ==
        "diverged"``, partial arrays) and the others go on to the end. Then ``"raise"`` (the
        default, as in :func:`rbfnn.simulate`) raises :class:`~rbfnn.errors.SimulationDiverged`
        whose ``.result`` is the list of every run's result; ``"return"`` returns that list.
        Ctrl-C raises :class:`~rbfnn.errors.SimulationInterrupted` whose ``.result`` is the
        list of the runs' partial results.
    setup : bool
        Set each controller up first, for its run's loop (as :func:`rbfnn.simulate` does).
    sensing, actuation : Sensing or Actuation, or a sequence of B, optional
        As in :func:`rbfnn.simulate`: one for every run, or one per run (None: ideal). Each
        run draws its noise from its own seed, so a batch equals its runs one by one.
    callback_every : int, deprecated
        Ticks between callbacks; use ``callback_dt``.

    Returns
    -------
    list of Result, length B

    Raises
    ------
    rbfnn.errors.ParameterError
        As :func:`rbfnn.simulate`, before any work is done.
    """
    options = {k: v for k, v in locals().items() if k in OPTIONS}
    run = check_run(
        "simulate_batch",
        robot,
        controllers,
        trajectory,
        duration,
        batched=True,
        plants=plants,
        **options,
    )
    return execute(run)
