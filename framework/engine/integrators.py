"""Plant integrators over one substep of the hold interval, by name (as ``solve_ivp``'s METHODS).

Each takes the state ``(q, v)``, the held torque ``tau``, the step sizes ``h = (h, h/2, h/6)``
(arrays shaped like ``v``: an array times an array is cheaper than a float times an array in
NumPy) and the plant's ``accel(q, v, tau)`` and ``add(q, dq)`` (:class:`~.plant.PlantStep`),
and returns the state one substep later. The same code steps one run's (n,) arrays and a
batch's (B, n) arrays.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["INTEGRATORS", "rk4", "euler"]

Accel = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
Add = Callable[[np.ndarray, np.ndarray], np.ndarray]


def rk4(
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    h: tuple[np.ndarray, np.ndarray, np.ndarray],
    accel: Accel,
    add: Add,
) -> tuple[np.ndarray, np.ndarray]:
    """Classical fourth-order Runge-Kutta on ``q' = v``, ``v' = accel(q, v, tau)``.

    The positions of the stages are taken on the configuration manifold (``add`` is
    ``pin.integrate``), from ``q`` each time.
    """
    h1, h2, h6 = h
    a1 = accel(q, v, tau)
    v2 = v + h2 * a1
    a2 = accel(add(q, h2 * v), v2, tau)
    v3 = v + h2 * a2
    a3 = accel(add(q, h2 * v2), v3, tau)
    v4 = v + h1 * a3
    a4 = accel(add(q, h1 * v3), v4, tau)
    s23 = v2 + v3
    q = add(q, h6 * (v + v4 + s23 + s23))
    s23 = a2 + a3
    return q, v + h6 * (a1 + a4 + s23 + s23)


def euler(
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    h: tuple[np.ndarray, np.ndarray, np.ndarray],
    accel: Accel,
    add: Add,
) -> tuple[np.ndarray, np.ndarray]:
    """Semi-implicit (symplectic) Euler: the velocity first, then the position with it."""
    v = v + h[0] * accel(q, v, tau)
    return add(q, h[0] * v), v


#: Integrators by name.
INTEGRATORS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "rk4": rk4,
    "euler": euler,
}
