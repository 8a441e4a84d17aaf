"""Defaults that work on an arm nobody tuned.

Each rule is a small function, documented here and overridable by passing the parameter
explicitly to the controller.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["default_gains", "default_sigma", "default_ctc_gains", "DEFAULT_M"]

#: Default number of K-means nodes, whatever the number of joints (the paper's choice).
DEFAULT_M = 20


def default_gains(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    dt: float,
    *,
    bandwidth: float = 20.0,
    k1: float = 10.0,
    samples: int = 64,
) -> tuple[np.ndarray, np.ndarray]:
    """Default ``K1`` and ``K2`` from the arm's inertia along the trajectory.

    The closed loop of a PD-plus-feedforward controller obeys ``M e2' = -K2 e2 + ...``, so
    joint ``i``'s composite error decays at about ``K2_i / M_ii``. The rule makes that rate the
    same on every joint:

    - ``K2_i = lambda2 * max_t M_ii(q_d(t))`` with ``lambda2 = min(bandwidth, 0.1 / dt)`` 1/s
      (the cap keeps ``lambda2 dt <= 0.1``, well inside the stable range of the sampled loop);
    - ``K1_i = min(k1, 0.05 / dt)`` 1/s, the corner frequency of ``e2 = e1' + K1 e1``.

    Parameters
    ----------
    robot : Robot
    trajectory : PeriodicTrajectory
    dt : float
        Control period, s.
    bandwidth : float
        ``lambda2`` before the cap, 1/s.
    k1 : float
        ``K1`` before the cap, 1/s.
    samples : int
        Points per period at which ``M(q_d(t))`` is evaluated.

    Returns
    -------
    K1, K2 : numpy.ndarray, shape (nv,)
        In 1/s and N m s/rad.
    """
    t = np.linspace(0.0, trajectory.period, samples, endpoint=False)
    q, _, _ = trajectory.evaluate(t)
    cfg = robot.configuration(q)
    diag = np.max([np.diag(robot.mass_matrix(c)) for c in cfg], axis=0)
    lam2 = min(bandwidth, 0.1 / dt)
    K2 = lam2 * diag
    K1 = np.full(robot.nv, min(k1, 0.05 / dt))
    return K1, K2


def default_sigma(centers: np.ndarray, factor: float = 1.0) -> float:
    """Default RBF width from the node spacing.

    ``sigma = factor * median_j min_{k != j} ||mu_j - mu_k||``: the median distance from a node
    to its nearest neighbour, so that consecutive nodes along the path overlap (at the midpoint
    between two neighbours each Gaussian is ``exp(-1/4) ~ 0.78``). For the paper's 20 K-means
    nodes this gives about 0.93, near the paper's 1.1. A single node gets ``sigma = 1``.

    Parameters
    ----------
    centers : numpy.ndarray, shape (m, p)
    factor : float

    Returns
    -------
    float
    """
    c = np.asarray(centers, dtype=float)
    if len(c) < 2:
        return 1.0
    from sklearn.neighbors import NearestNeighbors

    dist, _ = NearestNeighbors(n_neighbors=2).fit(c).kneighbors(c)
    spacing = float(np.median(dist[:, 1]))
    return factor * spacing if spacing > 0 else 1.0


def default_ctc_gains(dt: float, omega: float = 10.0) -> tuple[float, float]:
    """Computed-torque gains ``kp = w^2``, ``kd = 2 w`` (critically damped).

    ``w = min(omega, 0.1 / dt)`` rad/s.
    """
    w = min(omega, 0.1 / dt)
    return w * w, 2.0 * w
