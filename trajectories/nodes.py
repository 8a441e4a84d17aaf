"""Placing the RBF hidden nodes: K-means along the trajectory (RBFNN-O) or a lattice (RBFNN-L)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from rbfnn.errors import ParameterError

__all__ = [
    "kmeans_centers",
    "lattice_centers",
    "lattice_size",
    "lattice_levels_for",
    "nearest_distances",
    "one_openmp_thread",
]


def one_openmp_thread():
    """A context in which scikit-learn's OpenMP code runs on one thread.

    Three reasons. GNU OpenMP's thread pool does not survive fork(), so a process that ran
    K-means multi-threaded and then forks workers (rbfnn.parallel, sweeps) deadlocks when a
    worker runs K-means again. An idle pool spins for a while after its last task and takes
    CPU from the simulation loop that follows a controller's setup (about 10 % of the first
    tens of milliseconds on two cores). And one thread is faster on these small problems.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="openmp")


def nearest_distances(points: np.ndarray, queries: np.ndarray, k: int) -> np.ndarray:
    """Distances from each query to its ``k`` nearest ``points`` (scikit-learn, one thread).

    Parameters
    ----------
    points : numpy.ndarray, shape (P, p)
    queries : numpy.ndarray, shape (K, p)
    k : int

    Returns
    -------
    numpy.ndarray, shape (K, k)
        Sorted, nearest first.
    """
    from sklearn.neighbors import NearestNeighbors

    with one_openmp_thread():
        nn = NearestNeighbors(n_neighbors=int(k)).fit(np.asarray(points, dtype=float))
        return nn.kneighbors(np.asarray(queries, dtype=float))[0]


def kmeans_centers(
    Z: ArrayLike, m: int, *, seed: int = 0, n_init: int = 10, max_iter: int = 300
) -> np.ndarray:
    """Hidden-node centres by K-means over samples of ``Z_d`` (scikit-learn, seeded).

    Parameters
    ----------
    Z : array_like, shape (K, p)
        Samples of the network input.
    m : int
        Number of centres.
    seed : int
        ``random_state`` of :class:`sklearn.cluster.KMeans`.
    n_init : int
        Restarts; the best (lowest inertia) is kept. The paper used 100.
    max_iter : int
        Lloyd iterations per restart.

    Returns
    -------
    numpy.ndarray, shape (m, p)
        Centres, sorted along the trajectory (by the sample index nearest to each), so that
        the node order follows the path.

    Raises
    ------
    rbfnn.errors.ParameterError
        ``m`` is not a positive integer, or exceeds the number of distinct samples.
    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim != 2 or not np.all(np.isfinite(Z)):
        raise ParameterError(
            f"The 'Z' parameter of kmeans_centers must be a finite 2-D array (samples, inputs). "
            f"Got shape {Z.shape} instead."
        )
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise ParameterError(
            f"The 'm' parameter of kmeans_centers must be a positive integer. Got {m!r} instead."
        )
    distinct = len(np.unique(np.round(Z, 12), axis=0))
    if m > distinct:
        raise ParameterError(
            f"The 'm' parameter of kmeans_centers must not exceed the number of distinct samples "
            f"of Z_d ({distinct}). Got {m} instead; sample the trajectory more densely or use "
            "fewer nodes."
        )
    from sklearn.cluster import KMeans

    km = KMeans(n_clusters=int(m), n_init=int(n_init), max_iter=int(max_iter), random_state=seed)
    with one_openmp_thread():
        km.fit(Z)
    centers = km.cluster_centers_
    # Order the nodes along the path: by the index of the sample closest to each centre.
    d2 = ((Z[:, None, :] - centers[None, :, :]) ** 2).sum(-1) if len(Z) * m < 5e6 else None
    if d2 is not None:
        centers = centers[np.argsort(np.argmin(d2, axis=0))]
    return np.ascontiguousarray(centers)


def lattice_size(levels_per_dim: int, dim: int) -> int:
    """Number of lattice nodes, ``levels_per_dim ** dim`` (exact, Python int)."""
    return int(levels_per_dim) ** int(dim)


def lattice_levels_for(Z: ArrayLike, levels: int) -> list[np.ndarray]:
    """Evenly spaced levels spanning each input's range over the samples ``Z`` (K, p)."""
    Z = np.asarray(Z, dtype=float)
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    return [np.linspace(a, b, levels) if b > a else np.full(1, a) for a, b in zip(lo, hi)]


def lattice_centers(
    levels: Sequence[ArrayLike] | ArrayLike, dim: int | None = None, *, max_nodes: int = 2_000_000
) -> np.ndarray:
    """Centres on a full lattice (the Cartesian product of per-input levels).

    Parameters
    ----------
    levels : sequence of array_like, or array_like
        One array of levels per input, or one array used for all ``dim`` inputs (then ``dim``
        is required). The paper's RBFNN-L uses ``levels=[-1, 0, 1], dim=6``.
    dim : int, optional
        Input dimension when ``levels`` is a single array.
    max_nodes : int
        Refuse lattices larger than this (the node count grows as ``levels ** dim``).

    Returns
    -------
    numpy.ndarray, shape (prod(len(levels_i)), p)
    """
    if dim is not None:
        per = [np.asarray(levels, dtype=float).ravel()] * int(dim)
    else:
        per = [np.asarray(lv, dtype=float).ravel() for lv in levels]  # type: ignore[union-attr]
    if not per or any(lv.size == 0 for lv in per):
        raise ParameterError("The 'levels' parameter of lattice_centers must be non-empty.")
    total = int(np.prod([lv.size for lv in per], dtype=object))
    if total > max_nodes:
        raise ParameterError(
            f"The lattice of lattice_centers would have {total} nodes, more than max_nodes = "
            f"{max_nodes}; use fewer levels or K-means centres."
        )
    return np.array(list(itertools.product(*per)), dtype=float)
