"""Plant integrators over one substep of the hold interval, by name (as ``solve_ivp``'s METHODS).

Each is built once per run from the plant's ``accel(q, v, tau)`` and ``add(q, dq)``
(:class:`~.plant.PlantStep`) and the step size ``h``, an array shaped like ``v`` (an array times
an array is cheaper than a float times an array in NumPy), and returns the substep ``(q, v,
tau) -> (q, v)`` with the torque held. The same code steps one run's (n,) arrays and a batch's
(B, n) arrays.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["INTEGRATORS", "rk4", "euler", "hold_step"]

Accel = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
Add = Callable[[np.ndarray, np.ndarray], np.ndarray]
Step = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def rk4(accel: Accel, add: Add, h: np.ndarray) -> Step:
    """Classical fourth-order Runge-Kutta on ``q' = v``, ``v' = accel(q, v, tau)``.

    The positions of the stages are taken on the configuration manifold (``add`` is
    ``pin.integrate``), from ``q`` each time.
    """
    h2, h6 = 0.5 * h, h / 6.0

    # What the step uses is bound as defaults, not closed over: on the per-tick path, local
    # loads are cheaper than closure cells (measured: 1 us of a 20 us UR5 tick).
    def step(q, v, tau, accel=accel, add=add, h=h, h2=h2, h6=h6):
        a1 = accel(q, v, tau)
        v2 = v + h2 * a1
        a2 = accel(add(q, h2 * v), v2, tau)
        v3 = v + h2 * a2
        a3 = accel(add(q, h2 * v2), v3, tau)
        v4 = v + h * a3
        a4 = accel(add(q, h * v3), v4, tau)
        s23 = v2 + v3
        q = add(q, h6 * (v + v4 + s23 + s23))
        s23 = a2 + a3
        return q, v + h6 * (a1 + a4 + s23 + s23)

    return step


def euler(accel: Accel, add: Add, h: np.ndarray) -> Step:
    """Semi-implicit (symplectic) Euler: the velocity first, then the position with it."""

    def step(q, v, tau, accel=accel, add=add, h=h):  # defaults, as in rk4
        v = v + h * accel(q, v, tau)
        return add(q, h * v), v

    return step


#: Integrators by name: ``INTEGRATORS[name](accel, add, h)`` is the substep ``(q, v, tau) ->
#: (q, v)``.
INTEGRATORS: dict[str, Callable[[Accel, Add, np.ndarray], Step]] = {
    "rk4": rk4,
    "euler": euler,
}


def hold_step(name: str, accel: Accel, add: Add, dt: float, substeps: int, shape) -> Step:
    """The plant over one hold interval ``dt``: ``substeps`` steps of ``INTEGRATORS[name]``.

    ``shape`` is the velocity's, (nv,) or (B, nv). With one substep this is the integrator's
    own step, called once per tick with no loop around it.
    """
    step = INTEGRATORS[name](accel, add, np.full(shape, dt / substeps))
    if substeps == 1:
        return step
    steps = range(substeps)

    def hold(q, v, tau, step=step, steps=steps):
        for _ in steps:
            q, v = step(q, v, tau)
        return q, v

    return hold
