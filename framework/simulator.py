"""``simulate``: one sampled controller on a continuous plant (an entry to :mod:`rbfnn.engine`).

The controller runs every ``control_dt`` and its torque is held (zero-order hold) while the plant,
Pinocchio's ABA, is integrated over ``substeps`` steps of the hold interval by RK4 (default) or
semi-implicit Euler. The adaptation law is integrated at the control rate inside the controller.
:func:`rbfnn.batch.simulate_batch` runs B of these in lockstep through the same engine.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import Controller
from .deprecation import DEPRECATED
from .engine import INTEGRATORS, Actuation, Plant, Sensing, check_run, execute
from .engine.checks import OPTIONS
from .errors import SimulationDiverged, SimulationInterrupted
from .result import Result

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["simulate", "INTEGRATORS", "Plant", "SimulationDiverged", "SimulationInterrupted"]


def simulate(
    robot: Robot,
    controller: Controller | str,
    trajectory: PeriodicTrajectory,
    duration: float,
    *,
    control_dt: float = 1e-3,
    substeps: int = 1,
    integrator: str = "rk4",
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    plant: Plant | None = None,
    velocity_bound: float = 1e3,
    record_state_every: float | None = None,
    callback: Callable[[float, np.ndarray, np.ndarray], Any] | None = None,
    callback_dt: float = 0.01,
    progress: bool | str | Callable[[float], Any] = False,
    on_divergence: str = "raise",
    torque_limit: bool | np.ndarray = False,
    setup: bool = True,
    chunk: int = 4096,
    sensing: Sensing | None = None,
    actuation: Actuation | None = None,
    callback_every: int = DEPRECATED,
) -> Result:
    """Simulate a sampled controller tracking a periodic reference on an arm.

    Parameters
    ----------
    robot : Robot
        The arm. Controllers use it as their model unless given their own nominal model.
    controller : Controller or str
        A controller, or a registry name such as ``"rbfnn-o"``.
    trajectory : PeriodicTrajectory
        The reference, one coordinate per velocity DOF.
    duration : float
        Simulated time, s. The run has ``round(duration / control_dt)`` ticks.
    control_dt : float
        Control period (zero-order hold), s.
    substeps : int
        Plant integration steps per control period.
    integrator : {"rk4", "euler"}
        Classical RK4, or semi-implicit (symplectic) Euler.
    q0, v0 : numpy.ndarray, shapes (nq,), (nv,), optional
        Initial state. Default: the reference at ``t = 0``.
    plant : Plant, optional
        The simulated arm when it differs from ``robot`` (friction, payload). Default: ``robot``.
    velocity_bound : float
        A joint speed above this (rad/s), or a NaN/Inf, ends the run as diverged.
    record_state_every : float, optional
        Seconds of simulated time between snapshots of the controller's learned state (e.g.
        RBFNN weights) in ``result.extras``, rounded to whole ticks. Default: 1000 snapshots
        over the run, at most one every 10 ms.
    callback : callable, optional
        ``callback(t, q, q_des)`` every ``callback_dt`` (e.g. a live viewer). If it raises, it
        is disabled with a warning and the run goes on.
    callback_dt : float
        Seconds of simulated time between callbacks, rounded to whole ticks (at least one):
        every tick for ``callback_dt <= control_dt``. The default, 0.01 s, is every 10 ticks at
        1 kHz.
    progress : bool, str or callable
        Show a tqdm progress bar (a string is used as its label), or call ``progress(s)`` with
        the simulated seconds completed since the last call.
    on_divergence : {"raise", "return"}
        Raise :class:`~rbfnn.errors.SimulationDiverged` (the default; it holds the partial
        result in ``.result``), or return the partial result with ``status == "diverged"``.
        A KeyboardInterrupt (Ctrl-C) once the tick loop has started raises
        :class:`SimulationInterrupted`, which holds the ticks done so far in ``.result``
        (``status == "interrupted"``); during the controller's setup it stays a plain one.
    torque_limit : bool or array_like of shape (nv,)
        Saturate the applied torque: True at the plant URDF's effort limits, or at the given
        limits (N m). The recorded ``tau_fb``/``tau_ff`` are the controller's commands; how
        often each joint saturated is in ``result.meta["saturation"]`` and logged.
    setup : bool
        Call ``controller.setup(robot, trajectory, control_dt, lag=loop_lag(sensing,
        actuation), friction=plant.dry_friction)`` first (resetting it;
        :func:`rbfnn.engine.loop_lag`, so that the default gains are made for the loop's delays
        and velocity filter, and an RBFNN's nodes for the plant's declared dry friction). Pass
        False to continue from a controller's current state.
    chunk : int
        Ticks per precomputed block of reference and features (fewer when the controller's
        features would not fit in :data:`~rbfnn.engine.kernels.FEATURE_BUDGET` bytes, e.g. a
        large lattice).
    sensing : Sensing, optional
        What the controller measures: encoders, noise, a velocity estimate, a delay
        (:class:`~rbfnn.engine.sensing.Sensing`). Default: the exact state, at once. The
        result's ``q``, ``v``, ``e`` and metrics stay the plant's true state; ``q_meas``,
        ``v_meas`` hold what the controller saw.
    actuation : Actuation, optional
        What the plant receives: a command delay, a slew limit, a rotor inertia the model lacks,
        a motor's torque-speed envelope (:class:`~rbfnn.engine.actuation.Actuation`). Default:
        the command, as it is. The result's ``tau_applied`` holds what the plant received.
    callback_every : int, deprecated
        Ticks between callbacks; use ``callback_dt``.

    Returns
    -------
    Result

    Raises
    ------
    rbfnn.errors.ParameterError
        A bad parameter, or records that would not fit in the available memory (the message
        gives the size and the longest duration that fits), before any work is done.

    Notes
    -----
    Called from the main thread, the run holds BLAS to one thread (see
    :func:`rbfnn.parallel.one_blas_thread`): spinning BLAS threads would slow its loop.
    """
    options = {k: v for k, v in locals().items() if k in OPTIONS}
    run = check_run(
        "simulate",
        robot,
        [controller],
        [trajectory],
        duration,
        batched=False,
        plants=None if plant is None else [plant],
        threads=1,
        **options,
    )
    return execute(run)[0]
