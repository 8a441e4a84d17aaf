"""The linearized sampled loop of the feedback ``K2 e2``, with the real loop's delays and filter.

A digital controller reads the arm some ticks late (``sensor_delay``), differences its
positions for a velocity (through a first-order low-pass, ``cutoff``), and its command reaches
the motors some ticks later (``command_delay``). Each of these costs phase, and the feedback's
fast modes, which the ideal loop's gain rule lets run at ``a dt = 0.5``, lose it first: a
hobby-servo arm's coupled wrist mode at 500 1/s behind a 20 Hz velocity filter and two ticks of
delay is unstable, and its joints ring at about 35 Hz under PD and RBFNN-O alike.

:func:`loop_matrix` writes one tick of that loop, linearized about the reference with the
inertia and gravity's stiffness frozen at one point of it, as a matrix ``A`` of the state
(the plant's error and velocity, the positions the delays and the difference hold, the filter's
output, the commands in flight): the loop is stable where every eigenvalue of ``A`` is inside
the unit circle. The plant is integrated exactly over the hold (``expm`` of the continuous
error dynamics ``M x'' = -H x + u``, ``x = q - q_d``), so the model is the zero-order-hold loop
the engine simulates, without the encoder's rounding and noise, the slew limit or the
torque-speed envelope (none of which are linear).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

__all__ = ["LoopLag", "loop_matrix", "spectral_radius", "zoh_step"]

#: Where the controller's velocity comes from (see :class:`rbfnn.engine.Sensing`).
LAG_VELOCITIES = ("true", "sensor", "diff")


@dataclass(frozen=True)
class LoopLag:
    """The linear part of a loop's sensing and actuation chains.

    Parameters
    ----------
    sensor_delay : int
        Ticks between a measurement and its use.
    command_delay : int
        Ticks between a command and the plant's receiving it.
    velocity : {"true", "sensor", "diff"}
        The plant's velocity (delayed as the position is), or the backward difference of the
        measured positions.
    cutoff : float or None
        Cutoff of the first-order low-pass on the velocity, Hz; None for none.
    """

    sensor_delay: int = 0
    command_delay: int = 0
    velocity: str = "true"
    cutoff: float | None = None

    def __post_init__(self) -> None:
        if self.velocity not in LAG_VELOCITIES:
            raise ParameterError(
                f"The 'velocity' parameter of LoopLag must be one of {', '.join(LAG_VELOCITIES)}."
                f" Got {self.velocity!r} instead."
            )
        for name in ("sensor_delay", "command_delay"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ParameterError(
                    f"The {name!r} parameter of LoopLag must be a whole number of ticks >= 0. "
                    f"Got {value!r} instead."
                )

    @property
    def ideal(self) -> bool:
        """Whether the controller reads the exact state at once and its command acts at once."""
        return (
            self.sensor_delay == 0
            and self.command_delay == 0
            and self.velocity != "diff"
            and self.cutoff is None
        )

    def alpha(self, dt: float) -> float:
        """The low-pass's step ``1 - exp(-2 pi f_c dt)``; 1 without a filter."""
        return 1.0 if self.cutoff is None else -math.expm1(-2 * math.pi * self.cutoff * dt)


def zoh_step(M: np.ndarray, H: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold step of ``M x'' = -H x + u`` over ``dt``:
    ``[x; x']_{k+1} = Ad [x; x']_k + Bd u_k``, shapes (2n, 2n) and (2n, n)."""
    from scipy.linalg import expm

    n = len(M)
    Mi = np.linalg.inv(M)
    E = np.zeros((3 * n, 3 * n))
    E[:n, n : 2 * n] = np.eye(n) * dt
    E[n : 2 * n, :n] = -Mi @ H * dt
    E[n : 2 * n, 2 * n :] = Mi * dt
    F = expm(E)
    return F[: 2 * n, : 2 * n], F[: 2 * n, 2 * n :]


def loop_matrix(
    M: np.ndarray,
    H: np.ndarray,
    K1: np.ndarray,
    K2: np.ndarray,
    dt: float,
    lag: LoopLag,
    *,
    hold: tuple[np.ndarray, np.ndarray] | None = None,
    learning: float = 0.0,
) -> np.ndarray:
    """One tick of the linearized loop ``tau = K2 (e' + K1 e)`` behind ``lag``.

    The state at tick ``k`` holds, in blocks of n: the errors ``x_k .. x_{k-D}`` (``D =
    sensor_delay + 1``, the positions the delayed difference needs), the velocities ``x'_k ..
    x'_{k-sensor_delay}``, the filter's last output ``w_{k-1}`` and the commands in flight
    ``c_{k-1} .. c_{k-command_delay}``. The controller sees ``y_k = x_{k - sensor_delay}``, a
    velocity ``d_k`` (``(y_k - y_{k-1}) / dt``, or the delayed plant velocity), filters it,
    ``w_k = w_{k-1} + alpha (d_k - w_{k-1})``, and commands ``c_k = -K2 (w_k + K1 y_k)``; the
    plant receives ``c_{k - command_delay}`` over the hold.

    Parameters
    ----------
    M : numpy.ndarray, shape (n, n)
        Inertia at the linearization point, kg m^2.
    H : numpy.ndarray, shape (n, n)
        Gravity's (and the motion's) stiffness ``d RNEA / dq`` there, N m/rad.
    K1 : numpy.ndarray, shape (n,)
        1/s.
    K2 : numpy.ndarray, shape (n,)
        N m s/rad.
    dt : float
        Control period, s.
    lag : LoopLag
    hold : (numpy.ndarray, numpy.ndarray), optional
        :func:`zoh_step` of ``M`` and ``H`` at ``dt``, when already computed.
    learning : float
        With ``g > 0``, a learned torque ``u`` joins the command, ``c_k = -K2 (w_k + K1 y_k) +
        u_k``, and learns from the feedback it sees, ``u_{k+1} = u_k + g K2 e2_k``: an RBFNN's
        law ``W' = Gamma S e2`` with ``Gamma = rho K2`` and ``S`` frozen, ``g = rho dt |S|^2``
        (the worst case, where every node's answer adds up). The state then ends with ``u_k``.

    Returns
    -------
    numpy.ndarray, shape (N, N)
        ``N = n (sensor_delay + 2 + sensor_delay + 1 + 1 + command_delay)``, plus ``n`` with
        ``learning``.
    """
    n = len(K2)
    ds, dc = lag.sensor_delay, lag.command_delay
    D = ds + 1
    blocks = (D + 1) + (ds + 1) + 1 + dc + (learning > 0)
    N = blocks * n
    eye = np.eye(N)

    def block(i: int) -> slice:
        return slice(i * n, (i + 1) * n)

    X = [block(i) for i in range(D + 1)]
    V = [block(D + 1 + i) for i in range(ds + 1)]
    W = block(D + 1 + ds + 1)
    C = [None] + [block(D + 1 + ds + 2 + i) for i in range(dc)]  # C[i]: c_{k-i}
    Ad, Bd = zoh_step(M, H, dt) if hold is None else hold
    velocity = np.zeros((n, N))
    if lag.velocity == "diff":
        velocity[:, X[ds]] = np.eye(n) / dt
        velocity[:, X[ds + 1]] -= np.eye(n) / dt
    else:
        velocity[:, V[ds]] = np.eye(n)
    alpha = lag.alpha(dt)
    filtered = alpha * velocity
    filtered[:, W] += (1.0 - alpha) * np.eye(n)
    seen = np.zeros((n, N))
    seen[:, X[ds]] = np.eye(n)
    feedback = -np.asarray(K2, dtype=float)[:, None] * (
        filtered + np.asarray(K1, dtype=float)[:, None] * seen
    )
    command = feedback
    if learning > 0:
        U = block(blocks - 1)
        command = feedback + eye[U]
    applied = command if dc == 0 else eye[C[dc]]
    A = np.zeros((N, N))
    state = np.vstack([eye[X[0]], eye[V[0]]])
    A[X[0]] = Ad[:n] @ state + Bd[:n] @ applied
    A[V[0]] = Ad[n:] @ state + Bd[n:] @ applied
    for i in range(1, D + 1):
        A[X[i]] = eye[X[i - 1]]
    for i in range(1, ds + 1):
        A[V[i]] = eye[V[i - 1]]
    A[W] = filtered
    if dc:
        A[C[1]] = command
        for i in range(2, dc + 1):
            A[C[i]] = eye[C[i - 1]]
    if learning > 0:
        A[U] = eye[U] + learning * feedback
    return A


def spectral_radius(A: np.ndarray) -> float:
    """The largest ``|eigenvalue|`` of ``A``: below 1, the loop it steps is stable."""
    return float(np.max(np.abs(np.linalg.eigvals(A))))
