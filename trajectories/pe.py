"""Persistent-excitation level and node-distribution measures (the paper's Definition 1, Lemma 2).

For a network input ``Z_d(t)`` of period ``T`` and Gaussian nodes ``mu_j`` of width ``sigma``:

- the **PE level** is ``lambda_min(int_0^T S(Z_d) S(Z_d)^T dt)`` (s), the ``alpha_2`` of
  Definition 1 for ``T_0 = T``; the weights of the least-excited direction converge at a rate
  proportional to it;
- the **fill distance** is ``h = sup_{Z in Omega} min_j ||Z - mu_j||`` with ``Omega`` the
  trajectory itself: how far the trajectory ever gets from a node (approximation accuracy);
- the **separation distance** is ``q = min_{j != k} ||mu_j - mu_k|| / 2`` (the usual
  definition in scattered-data approximation): how close two nodes get (PE level, conditioning).

Lemma 2 states the trade-off these measure; Remark 5 asks the user to choose the number of nodes
``m`` by it. :func:`node_report` computes all of them for a set of nodes, and
:func:`comparable_lattice` builds the lattice of at least ``m`` nodes to compare against.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike
from rbfnn.errors import ParameterError

from .base import PeriodicTrajectory

__all__ = [
    "pe_matrix",
    "pe_level",
    "fill_distance",
    "separation_distance",
    "comparable_lattice",
    "NodeReport",
    "node_report",
]


def _period_samples(traj: PeriodicTrajectory, samples: int) -> tuple[np.ndarray, float]:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ParameterError(
            f"The 'samples' parameter must be an integer >= 2. Got {samples!r} instead."
        )
    t = np.arange(int(samples)) * (traj.period / samples)
    return traj.zd(t), traj.period / samples


def _activations(Z: np.ndarray, centers: ArrayLike, sigma: float) -> np.ndarray:
    from rbfnn.rbf import GaussianRBF

    return GaussianRBF(centers, sigma)(Z)


def pe_matrix(
    traj: PeriodicTrajectory, centers: ArrayLike, sigma: float, *, samples: int = 4096
) -> np.ndarray:
    """``int_0^T S(Z_d(t)) S(Z_d(t))^T dt`` over one period.

    The integrand is periodic and smooth, so the rectangle rule on a uniform grid (here
    ``samples`` points) converges spectrally.

    Parameters
    ----------
    traj : PeriodicTrajectory
    centers : array_like, shape (m, 3n)
    sigma : float
        Gaussian width (``S_j = exp(-||Z - mu_j||^2 / sigma^2)``).
    samples : int
        Quadrature points per period.

    Returns
    -------
    numpy.ndarray, shape (m, m)
        In s.
    """
    Z, h = _period_samples(traj, samples)
    S = _activations(Z, centers, sigma)
    return (S.T @ S) * h


def pe_level(
    traj: PeriodicTrajectory, centers: ArrayLike, sigma: float, *, samples: int = 4096
) -> float:
    """The PE level ``lambda_min(int_0^T S S^T dt)``, s (see :func:`pe_matrix`)."""
    G = pe_matrix(traj, centers, sigma, samples=samples)
    return float(max(np.linalg.eigvalsh(G)[0], 0.0))


def fill_distance(Z: ArrayLike, centers: ArrayLike) -> float:
    """``max_k min_j ||Z_k - mu_j||`` over samples ``Z`` (K, p) of the trajectory."""
    from .nodes import nearest_distances

    return float(nearest_distances(centers, Z, 1).max())


def separation_distance(centers: ArrayLike) -> float:
    """``min_{j != k} ||mu_j - mu_k|| / 2``; ``inf`` for a single node."""
    c = np.asarray(centers, dtype=float)
    if len(c) < 2:
        return float("inf")
    from .nodes import nearest_distances

    return float(nearest_distances(c, c, 2)[:, 1].min()) / 2.0


def comparable_lattice(Z: ArrayLike, m: int) -> tuple[np.ndarray, list[int]]:
    """The lattice of at least ``m`` nodes that spans the sampled inputs most evenly.

    Starting from one level per input (at the middle of its range), a level is added, one at a
    time, to the input whose level spacing ``range / levels`` is the largest, until the
    product of the level counts reaches ``m``. Inputs with ``L >= 2`` levels get
    ``linspace(min, max, L)``. In 3n dimensions a full lattice with even two levels per input
    has ``2^(3n)`` nodes, so this is the smallest lattice that is a fair comparison with ``m``
    K-means nodes.

    Parameters
    ----------
    Z : array_like, shape (K, p)
        Samples of the network input.
    m : int
        Minimum number of nodes.

    Returns
    -------
    centers : numpy.ndarray, shape (M, p)
        ``M >= m`` lattice nodes (``M`` may exceed ``m``: adding a level multiplies ``M``).
    levels : list of int, length p
        Levels per input.
    """
    from .nodes import lattice_centers

    Z = np.asarray(Z, dtype=float)
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise ParameterError(
            f"The 'm' parameter of comparable_lattice must be a positive integer. Got {m!r} "
            "instead."
        )
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    rng = hi - lo
    levels = [1] * Z.shape[1]
    if not np.any(rng > 0):
        raise ParameterError("comparable_lattice needs samples that vary in at least one input.")
    while int(np.prod(levels)) < m:
        spacing = [r / lv if r > 0 else -1.0 for r, lv in zip(rng, levels)]
        levels[int(np.argmax(spacing))] += 1
    per = [
        np.linspace(a, b, lv) if lv > 1 else np.array([(a + b) / 2])
        for a, b, lv in zip(lo, hi, levels)
    ]
    return lattice_centers(per), levels


@dataclass(frozen=True)
class NodeReport:
    """PE level and node-distribution measures of one node set on one trajectory.

    Attributes
    ----------
    kind : str
        ``"kmeans"`` or ``"lattice"`` (or ``"given"``).
    m : int
        Number of nodes.
    sigma : float
        Gaussian width used.
    pe_level : float
        ``lambda_min(int_0^T S S^T dt)``, s.
    pe_upper : float
        ``lambda_max`` of the same matrix (Definition 1's ``alpha_1``), s.
    fill_distance, separation_distance : float
        See the module notes (input units).
    levels : list of int or None
        Lattice levels per input.
    """

    kind: str
    m: int
    sigma: float
    pe_level: float
    pe_upper: float
    fill_distance: float
    separation_distance: float
    levels: list[int] | None = None

    def to_dict(self) -> dict:
        """JSON-able form."""
        return asdict(self)


def node_report(
    traj: PeriodicTrajectory,
    centers: ArrayLike,
    sigma: float | None = None,
    *,
    kind: str = "given",
    samples: int = 4096,
    levels: list[int] | None = None,
) -> NodeReport:
    """PE level, fill and separation distances of ``centers`` along ``traj``.

    Parameters
    ----------
    traj : PeriodicTrajectory
    centers : array_like, shape (m, 3n)
    sigma : float, optional
        Gaussian width; default :func:`rbfnn.defaults.default_sigma` of the nodes (the width
        RBFNN would use with ``sigma="auto"``).
    kind : str
        A label for the report.
    samples : int
        Points per period for the PE integral and the fill distance.
    levels : list of int, optional
        Lattice levels, stored in the report.

    Returns
    -------
    NodeReport
    """
    from rbfnn.defaults import default_sigma

    c = np.asarray(centers, dtype=float)
    s = default_sigma(c) if sigma is None else float(sigma)
    Z, h = _period_samples(traj, samples)
    S = _activations(Z, c, s)
    eig = np.linalg.eigvalsh((S.T @ S) * h)
    return NodeReport(
        kind=kind,
        m=len(c),
        sigma=s,
        pe_level=float(max(eig[0], 0.0)),
        pe_upper=float(eig[-1]),
        fill_distance=fill_distance(Z, c),
        separation_distance=separation_distance(c),
        levels=levels,
    )
