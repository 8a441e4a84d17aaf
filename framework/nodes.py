"""The RBF hidden nodes: where they go, how wide they are, and how well the reference excites them.

Everything about nodes is here, for every caller (the controllers, ``rbfnn nodes``, the paper,
the benchmarks):

- sampling the network input ``Z_d = [q_d, q'_d, q''_d]`` at the control rate
  (:func:`network_input`, :func:`sample_zd`);
- placement by K-means along the sampled ``Z_d`` (RBFNN-O, :func:`kmeans_centers`) or on a
  lattice (RBFNN-L, :func:`lattice_centers`, :func:`lattice_levels_for`,
  :func:`comparable_lattice`);
- placement at random or by a Latin hypercube in the box ``Z_d`` spans (:func:`box_centers`),
  the schemes that test *where* the nodes go at equal ``m``;
- the width rules (:func:`default_sigma` for nodes on the orbit, :func:`scheme_sigma` for
  every scheme);
- the persistent-excitation level and the node-distribution distances of the paper's
  Definition 1 and Lemma 2 (:func:`pe_matrix`, :func:`pe_level`, :func:`fill_distance`,
  :func:`separation_distance`, :func:`node_report`).

For a network input ``Z_d(t)`` of period ``T`` and Gaussian nodes ``mu_j`` of width ``sigma``:

- the **PE level** is ``lambda_min(int_0^T S(Z_d) S(Z_d)^T dt)`` (s), the ``alpha_2`` of
  Definition 1 for ``T_0 = T``; the weights of the least-excited direction converge at a rate
  proportional to it;
- the **fill distance** is ``h = sup_{Z in Omega} min_j ||Z - mu_j||`` with ``Omega`` the
  trajectory itself: how far the trajectory ever gets from a node (approximation accuracy);
- the **separation distance** is ``q = min_{j != k} ||mu_j - mu_k|| / 2`` (the usual
  definition in scattered-data approximation): how close two nodes get (PE level, conditioning).

Lemma 2 states the trade-off these measure; Remark 5 asks the user to choose the number of nodes
``m`` by it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from rbfnn.trajectories.sampling import period_times

from .errors import ParameterError
from .rbf import GaussianRBF
from .validation import check_choice, check_int, check_positive_scalar, finite_array

if TYPE_CHECKING:
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = [
    "KMEANS_MAX_SAMPLES",
    "network_input",
    "sample_zd",
    "kmeans_centers",
    "lattice_centers",
    "lattice_size",
    "lattice_levels_for",
    "comparable_lattice",
    "family_centers",
    "NODE_SCHEMES",
    "box_centers",
    "place_nodes",
    "scheme_sigma",
    "default_sigma",
    "lattice_nearest",
    "nearest_distances",
    "fill_distance",
    "separation_distance",
    "pe_matrix",
    "pe_level",
    "NodeReport",
    "node_report",
    "one_openmp_thread",
]

#: Most samples of ``Z_d`` the node placement (K-means, the lattice's ranges) looks at. Above
#: it the ticks are subsampled evenly (every ``ceil(ticks / KMEANS_MAX_SAMPLES)``-th): one period
#: at 1 kHz (6283 ticks for a 2 pi s reference) or the paper's 6300 are far below it and are
#: used whole, while at 100 kHz K-means sees 50,000 samples, not millions of near-duplicates.
KMEANS_MAX_SAMPLES = 50_000


def network_input(q_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray) -> np.ndarray:
    """The network input ``Z_d = [q_d, q'_d, q''_d]``: (..., nv) x 3 -> (..., 3 nv)."""
    return np.concatenate((q_d, v_d, a_d), axis=-1)


def sample_zd(
    trajectory: PeriodicTrajectory,
    dt: float,
    *,
    ticks: int | None = None,
    periods: float = 1.0,
    max_samples: int | None = KMEANS_MAX_SAMPLES,
) -> tuple[np.ndarray, np.ndarray]:
    """``Z_d`` at the control ticks ``t_k = k dt`` from ``t = 0``, with a stride.

    Parameters
    ----------
    trajectory : PeriodicTrajectory
    dt : float
        Control period (sample spacing), s.
    ticks : int, optional
        Number of ticks to cover; default ``periods`` periods' worth (at least 2).
    periods : float
        Length of the stretch in periods, when ``ticks`` is not given.
    max_samples : int or None
        At most this many samples: every ``ceil(ticks / max_samples)``-th tick is kept (all of
        them below it). None keeps every tick.

    Returns
    -------
    t : numpy.ndarray, shape (K,)
        Sample times, s.
    Z : numpy.ndarray, shape (K, 3n)
        ``[q_d, q'_d, q''_d]`` (rad, rad/s, rad/s^2; m, m/s, m/s^2 on prismatic joints).

    Raises
    ------
    rbfnn.errors.ParameterError
        A non-positive ``dt``, ``ticks``, ``periods`` or ``max_samples``.
    """
    dt = check_positive_scalar(dt, "dt", "sample_zd")
    if ticks is None:
        periods = check_positive_scalar(periods, "periods", "sample_zd")
        ticks = max(2, int(round(periods * trajectory.period / dt)))
    ticks = check_int(ticks, "ticks", "sample_zd")
    if max_samples is not None:
        max_samples = check_int(max_samples, "max_samples", "sample_zd")
    stride = 1 if max_samples is None else -(-ticks // max_samples)
    t = np.arange(0, ticks, stride) * dt
    return t, trajectory.zd(t)


def family_centers(
    references: Sequence[PeriodicTrajectory],
    m: int,
    dt: float,
    *,
    scheme: str = "kmeans",
    seconds: float = 300.0,
    seed: int = 0,
    n_init: int = 10,
) -> np.ndarray:
    """Nodes placed over several references at once (a family, of which a run sees another).

    ``Z_d`` of every reference is sampled at the control ticks over its first ``seconds`` (or
    its period, if shorter), all of them thinned alike so that together they hold at most
    :data:`KMEANS_MAX_SAMPLES` samples.

    Parameters
    ----------
    references : sequence of PeriodicTrajectory
    m : int
        Nodes (K-means), or the least number of them (the lattice).
    dt : float
        Control period, s.
    scheme : str
        One of :data:`NODE_SCHEMES`, placed over all the samples (:func:`place_nodes`).
    seconds : float
        How much of each reference is sampled, s.
    seed, n_init : int
        K-means' ``random_state`` and restarts.

    Returns
    -------
    numpy.ndarray, shape (M, 3 n)
    """
    if not references:
        raise ParameterError("family_centers needs at least one reference.")
    ticks = [max(2, int(round(min(seconds, r.period) / dt))) for r in references]
    cap = max(1, KMEANS_MAX_SAMPLES // len(references))
    Z = np.vstack(
        [
            sample_zd(r, dt, ticks=k, max_samples=cap)[1]
            for r, k in zip(references, ticks, strict=True)
        ]
    )
    return place_nodes(Z, scheme, m, seed=seed, n_init=n_init, owner="family_centers")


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
    Z = finite_array(Z, "Z", "kmeans_centers", ndim=2, shape="(samples, inputs)")
    m = check_int(m, "m", "kmeans_centers")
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
    return [
        np.linspace(a, b, levels) if b > a else np.full(1, a) for a, b in zip(lo, hi, strict=True)
    ]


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


def default_sigma(centers: np.ndarray, factor: float = 1.0) -> float:
    """Default RBF width from the node spacing.

    ``sigma = factor * median_j min_{k != j} ||mu_j - mu_k||``: the median distance from a node
    to its nearest neighbour, so that consecutive nodes along the path overlap (at the midpoint
    between two neighbours each Gaussian is ``exp(-1/4) ~ 0.78``) and ``|S(Z_d)|^2`` stays
    near 1.2 along the trajectory whatever the dimension. Wider Gaussians approximate better
    but lower the PE level steeply (Lemma 2); this is the balance that converges within a few
    hundred periods. For the paper's reference and 20 K-means nodes it gives 0.54 (the paper
    used 1.1). A single node gets ``sigma = 1``.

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
    nearest = lattice_nearest(c)
    if nearest is None:
        nearest = nearest_distances(c, c, 2)[:, 1]
    spacing = float(np.median(nearest))
    return factor * spacing if spacing > 0 else 1.0


def lattice_nearest(centers: np.ndarray) -> np.ndarray | None:
    """Each node's distance to its nearest other node, when the nodes form a full lattice.

    On the Cartesian product of per-input levels, a node's nearest neighbour is the adjacent
    level on one input (every other node differs on that input by at least as much), so the
    distance is the smallest gap to an adjacent level over the inputs: the same numbers a
    neighbour search gives (the other coordinates are equal, and ``sqrt(d^2) = |d|`` in floating
    point), in O(m p) instead of a tree search in 3n dimensions (74 s for a 531,441-node
    lattice in 12-D).

    Parameters
    ----------
    centers : numpy.ndarray, shape (m, p)

    Returns
    -------
    numpy.ndarray, shape (m,), or None
        None when the nodes are not a full lattice (K-means, random nodes).
    """
    c = np.asarray(centers, dtype=float)
    axes = []
    for column in c.T:
        axes.append(np.unique(column))
        if math.prod(len(a) for a in axes) > len(c):
            return None
    if math.prod(len(a) for a in axes) != len(c):
        return None
    index = [np.searchsorted(a, column) for a, column in zip(axes, c.T, strict=True)]
    shape = tuple(len(a) for a in axes)
    if len(np.unique(np.ravel_multi_index(index, shape))) != len(c):
        return None  # repeated nodes: not the product of the levels
    nearest = np.full(len(c), np.inf)
    for a, i in zip(axes, index, strict=True):
        if len(a) < 2:
            continue
        gap = np.diff(a)
        adjacent = np.minimum(np.append(gap, np.inf), np.insert(gap, 0, np.inf))
        np.minimum(nearest, adjacent[i], out=nearest)
    return nearest


#: Node placements: on the orbit (K-means), on a lattice over the box ``Z_d`` spans, or ``m``
#: nodes in that box at random or by a Latin hypercube.
NODE_SCHEMES = ("kmeans", "lattice", "random", "lhs")


def box_centers(Z: ArrayLike, m: int, scheme: str = "random", seed: int = 0) -> np.ndarray:
    """``m`` nodes in the box the samples ``Z`` (K, p) span: uniformly at random
    (``"random"``) or by a Latin hypercube (``"lhs"``, ``scipy.stats.qmc``), seeded.

    Returns
    -------
    numpy.ndarray, shape (m, p)
    """
    from scipy.stats import qmc

    check_choice(scheme, "scheme", "box_centers", ("random", "lhs"))
    Z = np.asarray(Z, dtype=float)
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    if scheme == "random":
        u = np.random.default_rng(seed).random((int(m), Z.shape[1]))
    else:
        u = qmc.LatinHypercube(d=Z.shape[1], seed=seed).random(int(m))
    return lo + u * (hi - lo)


def place_nodes(
    Z: ArrayLike,
    scheme: str,
    m: int,
    *,
    seed: int = 0,
    n_init: int = 10,
    owner: str = "place_nodes",
) -> np.ndarray:
    """``m`` nodes of a scheme of :data:`NODE_SCHEMES` over the samples ``Z`` (K, p).

    ``"kmeans"``: :func:`kmeans_centers`; ``"random"``, ``"lhs"``: :func:`box_centers`;
    ``"lattice"``: the smallest lattice of at least ``m`` nodes (:func:`comparable_lattice`).

    Returns
    -------
    numpy.ndarray, shape (M, p)
        ``M = m``, or more for the lattice.
    """
    check_choice(scheme, "scheme", owner, NODE_SCHEMES)
    if scheme == "kmeans":
        return kmeans_centers(Z, m, seed=seed, n_init=n_init)
    if scheme == "lattice":
        return comparable_lattice(Z, m)[0]
    return box_centers(Z, m, scheme, seed=seed)


def scheme_sigma(centers: np.ndarray, Z: ArrayLike, scheme: str = "kmeans") -> float:
    """The width rule of a node scheme (s, in the input's units).

    - ``"kmeans"``: :func:`default_sigma`, the node spacing. K-means puts the nodes on the
      orbit, so the orbit's farthest point from a node (the fill distance) is within the
      spacing already;
    - a lattice, random or Latin-hypercube nodes fill a box of which the orbit is a thin curve:
      their spacing says nothing of how far the orbit passes from them. The width is then
      ``max(spacing, fill distance along Z)``, so that no point of the orbit is farther than
      one width from a node (its activation there is at least ``exp(-1)``). On the 2-joint
      chain's lattice it is 1.62 instead of the spacing's 0.59.

    Parameters
    ----------
    centers : numpy.ndarray, shape (m, p)
    Z : array_like, shape (K, p)
        Samples of the orbit.
    scheme : str
        One of :data:`NODE_SCHEMES`.
    """
    sigma = default_sigma(centers)
    if scheme == "kmeans":
        return sigma
    return max(sigma, fill_distance(np.asarray(Z, dtype=float), centers))


def _period_samples(traj: PeriodicTrajectory, samples: int, owner: str) -> tuple[np.ndarray, float]:
    """``Z_d`` at the ``samples`` points of one period (K, 3n), and their spacing, s."""
    samples = check_int(samples, "samples", owner, minimum=2)
    return traj.zd(period_times(traj, samples)), traj.period / samples


def _activations(Z: np.ndarray, centers: ArrayLike, sigma: float) -> np.ndarray:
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
    Z, h = _period_samples(traj, samples, "pe_matrix")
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
    return float(nearest_distances(centers, Z, 1).max())


def separation_distance(centers: ArrayLike) -> float:
    """``min_{j != k} ||mu_j - mu_k|| / 2``; ``inf`` for a single node."""
    c = np.asarray(centers, dtype=float)
    if len(c) < 2:
        return float("inf")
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
    Z = np.asarray(Z, dtype=float)
    m = check_int(m, "m", "comparable_lattice")
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    rng = hi - lo
    levels = [1] * Z.shape[1]
    if not np.any(rng > 0):
        raise ParameterError("comparable_lattice needs samples that vary in at least one input.")
    while int(np.prod(levels)) < m:
        spacing = [r / lv if r > 0 else -1.0 for r, lv in zip(rng, levels, strict=True)]
        levels[int(np.argmax(spacing))] += 1
    per = [
        np.linspace(a, b, lv) if lv > 1 else np.array([(a + b) / 2])
        for a, b, lv in zip(lo, hi, levels, strict=True)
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
        Gaussian width; default :func:`default_sigma` of the nodes (the width
        RBFNN uses with ``sigma="auto"`` and an explicit ``m``; with ``m="auto"`` it keeps
        it unless the capacity check finds a clearly better one).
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
    c = np.asarray(centers, dtype=float)
    s = default_sigma(c) if sigma is None else float(sigma)
    Z, h = _period_samples(traj, samples, "node_report")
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
