"""Finite Fourier series references, and random ones that respect a robot's limits.

``q_i(t) = c_i + sum_{k=1}^{H} (a_ki sin(k w t) + b_ki cos(k w t))`` with ``w = 2 pi / T``: an
exciting, smooth and exactly periodic reference for any number of joints, the usual choice for
identification and learning experiments on real arms.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from rbfnn.errors import ParameterError, TrajectoryError
from rbfnn.validation import check_finite_scalar, check_int, check_positive_scalar

from .base import PeriodicTrajectory, _check_period, _finite_array, check_periodic
from .effort import within_effort
from .limits import check_limits, check_margin, joint_limits
from .sampling import sample_period

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["FourierTrajectory", "conditioned_center", "DEFAULT_PERIOD", "DEFAULT_HARMONICS"]

#: Default period of :meth:`FourierTrajectory.random`, s (the paper's reference has 2 pi s).
DEFAULT_PERIOD = 2.0 * np.pi
#: Default number of harmonics of :meth:`FourierTrajectory.random`.
DEFAULT_HARMONICS = 3


def sinusoid_sum(
    phase: np.ndarray, w: np.ndarray, offset: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q = c + sum_k a_k sin(phase_k) + b_k cos(phase_k)`` and its first two time
    derivatives, for components of frequencies ``w`` (H,) rad/s whose phases (K, H) are
    ``w_k t`` reduced modulo 2 pi; ``offset`` (n,), ``a`` and ``b`` (H, n). Each (K, n)."""
    s, c = np.sin(phase), np.cos(phase)
    q = offset + s @ a + c @ b
    qd = (c * w) @ a - (s * w) @ b
    w2 = w * w
    qdd = -(s * w2) @ a - (c * w2) @ b
    return q, qd, qdd


class FourierTrajectory(PeriodicTrajectory):
    """A finite Fourier series on every joint, one common fundamental period.

    Parameters
    ----------
    offset : array_like, shape (n,)
        ``c``, rad (or m).
    sin_coeffs, cos_coeffs : array_like, shape (H, n)
        ``a_k`` and ``b_k``, harmonic ``k = 1 .. H`` in row ``k - 1``, rad (or m).
    period : float
        ``T``, s.

    Attributes
    ----------
    n, harmonics : int
    period, omega : float
        s and rad/s.
    """

    def __init__(
        self, offset: ArrayLike, sin_coeffs: ArrayLike, cos_coeffs: ArrayLike, period: float
    ) -> None:
        owner = "FourierTrajectory"
        self.offset = np.atleast_1d(_finite_array(offset, "offset", owner, ndim=1)).copy()
        self.n = self.offset.size
        if self.n == 0:
            raise TrajectoryError(
                f"The 'offset' parameter of {owner} must have one entry per joint. Got an empty "
                "array instead."
            )
        a = _finite_array(sin_coeffs, "sin_coeffs", owner, ndim=2)
        b = _finite_array(cos_coeffs, "cos_coeffs", owner, ndim=2)
        # One row per harmonic; a single harmonic may be given as a flat (n,) row.
        rows = [
            x.reshape(-1, self.n)
            if x.size % self.n == 0 and (x.ndim < 2 or x.shape[1] == self.n)
            else None
            for x in (a, b)
        ]
        if rows[0] is None or rows[1] is None or rows[0].shape != rows[1].shape:
            raise TrajectoryError(
                f"The Fourier coefficients of {owner} must both have shape (H, {self.n}), one "
                f"column per entry of 'offset'. Got {np.shape(sin_coeffs)} and "
                f"{np.shape(cos_coeffs)} instead."
            )
        a, b = rows
        self.sin_coeffs, self.cos_coeffs = a.copy(), b.copy()
        self.harmonics = a.shape[0]
        self.period = _check_period(period)
        self.omega = 2.0 * np.pi / self.period
        self._kw = self.omega * np.arange(1, self.harmonics + 1)
        check_periodic(self)

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        kw = self._kw
        # Reduce the phase modulo 2 pi per harmonic so that long runs keep full precision.
        phase = np.mod(t[:, None] * (kw / self.omega)[None, :], self.period) * self.omega
        return sinusoid_sum(phase, kw, self.offset, self.sin_coeffs, self.cos_coeffs)

    def scaled(self, s: float, about: str = "offset") -> FourierTrajectory:
        """This series with its excursion times ``s`` (0: a point).

        ``about="offset"`` scales it about its centre ``c``; ``about="start"`` about its value
        at ``t = 0``, ``q(0) + s (q(t) - q(0))``, which starts and ends each period where this
        series does and stays between ``q(0)`` and ``q(t)`` (so within any limits it keeps).
        """
        if about not in ("offset", "start"):
            raise ParameterError(
                "The 'about' parameter of FourierTrajectory.scaled must be 'offset' or 'start'. "
                f"Got {about!r} instead."
            )
        offset = self.offset
        if about == "start":  # q(0) = c + sum_k b_k
            offset = self.offset + (1.0 - s) * self.cos_coeffs.sum(axis=0)
        return type(self)(offset, s * self.sin_coeffs, s * self.cos_coeffs, self.period)

    def shifted(self, t0: float) -> FourierTrajectory:
        """This series started ``t0`` s later: ``q'(t) = q(t + t0)``, the same curve."""
        phase = self._kw * float(t0)  # harmonic k: k w t0
        c, s = np.cos(phase)[:, None], np.sin(phase)[:, None]
        a, b = self.sin_coeffs, self.cos_coeffs
        return type(self)(self.offset, a * c - b * s, a * s + b * c, self.period)

    def __repr__(self) -> str:
        return f"FourierTrajectory(n={self.n}, period={self.period:g}, harmonics={self.harmonics})"

    # ------------------------------------------------------------------------------ random
    @classmethod
    def random(
        cls,
        robot: Robot,
        period: float = DEFAULT_PERIOD,
        harmonics: int = DEFAULT_HARMONICS,
        seed: int = 0,
        *,
        margin: float = 0.1,
        max_amplitude: float = 1.0,
        center: str | ArrayLike = "conditioned",
        acceleration_limit: ArrayLike | None = None,
        decay: float = 1.0,
        effort: bool = True,
        accept: Callable[[FourierTrajectory], bool] | None = None,
    ) -> FourierTrajectory | None:
        """A seeded random series that stays inside the robot's limits with a margin.

        Coefficients are drawn as ``N(0, 1) / k^decay`` for harmonic ``k``; each joint's
        series is then scaled by the largest factor that keeps it within

        - ``[lower + margin * range, upper - margin * range]`` around ``center``, and within
          ``max_amplitude`` of it;
        - ``(1 - margin)`` times the velocity limit;
        - ``(1 - margin)`` times the acceleration limit;
        - with ``effort``, ``(1 - margin)`` times the URDF's effort limits for the torque the
          arm needs along the reference (RNEA on ``robot``): when the series above needs more,
          its excursion is scaled down, every joint by the same factor, until it fits
          (:func:`~rbfnn.trajectories.effort.within_effort`). A reference the motors cannot
          drive cannot be tracked by any controller; on long arms this is what bounds the
          amplitude.

        The result is checked with :func:`~rbfnn.trajectories.check_limits`.

        Parameters
        ----------
        robot : Robot
        period : float
            s.
        harmonics : int
            Number of harmonics ``H``.
        seed : int
            Seed of the coefficients.
        margin : float
            Fraction of each limit kept free, in ``[0, 0.5)``.
        max_amplitude : float
            Largest excursion from ``center``, rad (or m): the bound on joints without position
            limits (continuous joints) and a cap on the others.
        center : {"conditioned", "middle", "neutral"} or array_like, shape (nv,) or (m, nv)
            The offset ``c``. ``"conditioned"`` (default): the 16 best centres of
            :func:`conditioned_center`'s candidates (of candidates given as an (m, nv) array)
            each get the series scaled around them, and
            the reference whose whole path keeps the joint-space inertia best conditioned is
            kept (the smallest ``max_t lambda_max(D^1/2 M(q_d(t))^-1 D^1/2)`` with ``D =
            max_t diag M``: the quantity that caps the gains of
            :func:`rbfnn.defaults.default_gains`);
            ``"middle"``: the middle of each finite range (0 without one), which on many arms
            lines up two joint axes (Panda's joints 1 and 3, Kinova's folded arm);
            ``"neutral"``: Pinocchio's neutral configuration clipped into the margin; or given
            joint coordinates.
        acceleration_limit : float or array_like, optional
            rad/s^2; default :data:`~rbfnn.trajectories.limits.DEFAULT_ACCELERATION_LIMIT`.
        decay : float
            Spectral decay of the random coefficients.
        effort : bool
            Keep the torque the reference needs within the effort limits (joints without a
            limit are free). If the arm cannot even hold the centre of the reference, a
            warning says so and the excursion is left as the other limits set it.
        accept : callable, optional
            ``accept(traj) -> bool``, a further test of the finished reference (such as
            :func:`~rbfnn.trajectories.clearance.check_clearance`). With ``"conditioned"``, the
            candidates' references are tried from the best conditioned on, and the first it
            accepts is returned; with another ``center``, the one reference is tried.

        Returns
        -------
        FourierTrajectory or None
            None where ``accept`` takes none of the candidates.

        Raises
        ------
        rbfnn.errors.ParameterError
            Bad ``harmonics``, ``seed``, ``margin``, ``max_amplitude``, ``decay`` or ``center``.
        """
        owner = "FourierTrajectory.random"
        period = _check_period(period)
        check_int(harmonics, "harmonics", owner)
        check_int(seed, "seed", owner, minimum=0)
        margin = check_margin(margin, owner)
        max_amplitude = check_positive_scalar(max_amplitude, "max_amplitude", owner)
        decay = check_finite_scalar(decay, "decay", owner)
        lim = joint_limits(robot, acceleration_limit)
        lo, hi = lim["position"]
        finite = np.isfinite(lo) & np.isfinite(hi)
        span = np.where(finite, hi - lo, 0.0)
        lo_m = np.where(finite, lo + margin * span, -np.inf)
        hi_m = np.where(finite, hi - margin * span, np.inf)

        a, b = _random_harmonics(robot.nv, harmonics, seed, decay)
        around = _scaler(cls(np.zeros(robot.nv), a, b, period), lim, margin, max_amplitude,
                         lo_m, hi_m)  # fmt: skip
        if isinstance(center, str) and center == "conditioned":
            ranked = _conditioned_order(robot, around, lo_m, hi_m, _center_candidates(robot))
        elif not isinstance(center, str) and np.ndim(center) == 2:
            ranked = _conditioned_order(robot, around, lo_m, hi_m, _centers(center, robot.nv))
        else:
            ranked = [around(_center(robot, center, finite, lo, hi, lo_m, hi_m))]
        for traj in ranked if accept is not None else ranked[:1]:
            if effort:
                traj = within_effort(robot, traj, 1.0 - margin, 128 * harmonics + 256)
            check_limits(traj, robot, margin=margin, acceleration_limit=acceleration_limit)
            if accept is None or accept(traj):
                return traj
        return None


def _random_harmonics(
    n: int, harmonics: int, seed: int, decay: float
) -> tuple[np.ndarray, np.ndarray]:
    """Seeded ``a_k``, ``b_k`` (H, n), each ``N(0, 1) / k^decay`` for harmonic ``k``."""
    rng = np.random.default_rng(seed)
    k = np.arange(1, harmonics + 1)[:, None]
    a = rng.standard_normal((harmonics, n)) / k**decay
    b = rng.standard_normal((harmonics, n)) / k**decay
    return a, b


def _scaler(
    unit: FourierTrajectory,
    lim: dict,
    margin: float,
    max_amplitude: float,
    lo_m: np.ndarray,
    hi_m: np.ndarray,
) -> Callable[[np.ndarray], FourierTrajectory]:
    """The map from a centre ``c`` (nv,) to ``unit``'s series around it, each joint scaled by
    the largest factor that keeps it within ``[lo_m, hi_m]``, ``max_amplitude`` of ``c`` and
    ``1 - margin`` times the speed and acceleration limits ``lim``.

    ``unit`` is the series about 0 whose shape is kept; its extremes are sampled once.
    """
    p, dp, ddp = sample_period(unit, 256 * unit.harmonics + 512)
    pmax, pmin = p.max(axis=0), p.min(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        fixed = np.vstack(
            [
                max_amplitude / np.abs(p).max(axis=0),
                (1 - margin) * lim["velocity"] / np.abs(dp).max(axis=0),
                (1 - margin) * lim["acceleration"] / np.abs(ddp).max(axis=0),
            ]
        )

    def around(c: np.ndarray) -> FourierTrajectory:
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.vstack(
                [
                    np.where(pmax > 0, (hi_m - c) / pmax, np.inf),
                    np.where(pmin < 0, (c - lo_m) / -pmin, np.inf),
                ]
            )
        # The sampled maxima may miss the true ones by ~1e-4: keep 0.1 % in hand.
        scale = 0.999 * np.nan_to_num(np.vstack([room, fixed]), nan=np.inf).min(axis=0)
        return type(unit)(c, unit.sin_coeffs * scale, unit.cos_coeffs * scale, unit.period)

    return around


def _coupling(robot: Robot, q_angles: np.ndarray, D: np.ndarray | None = None) -> float:
    """``max_k lambda_max(D^1/2 M(q_k)^-1 D^1/2)``; ``D`` defaults to each ``diag M(q_k)``."""
    Ms = [robot.mass_matrix(q) for q in robot.configuration(np.atleast_2d(q_angles))]
    return _coupling_of(Ms, D)


def _coupling_of(Ms: list[np.ndarray], D: np.ndarray | None = None) -> float:
    """:func:`_coupling` from the mass matrices ``M(q_k)`` themselves."""
    worst = 0.0
    for M in Ms:
        d = np.sqrt(np.diag(M) if D is None else D)
        worst = max(
            worst, float(np.linalg.eigvalsh(np.linalg.inv(M) * d[:, None] * d[None, :])[-1])
        )
    return worst


def _centers(center, nv: int) -> np.ndarray:
    """Candidate centres given as an (m, nv) array, checked."""
    c = np.asarray(center, dtype=float)
    if c.shape[0] < 1 or c.shape[1] != nv or not np.all(np.isfinite(c)):
        raise ParameterError(
            f"The 'center' parameter of FourierTrajectory.random, given as candidate centres, "
            f"must be finite, of shape (m >= 1, {nv}). Got shape {c.shape} instead."
        )
    return c


def _conditioned_order(robot, around, lo_m, hi_m, cands, *, keep: int = 16, samples: int = 64):
    """The references around the best ``keep`` conditioned of the centres ``cands`` (m, nv),
    ordered by how well their whole path keeps the inertia conditioned for the gains of
    ``default_gains`` (best first)."""
    order = np.argsort([_coupling(robot, q) for q in cands])
    scored = []
    for i in order[:keep]:
        traj = around(np.clip(cands[i], lo_m, hi_m))
        q, _, _ = sample_period(traj, samples)
        # D and rho come from the same matrices: build each M(q_k) once.
        Ms = [robot.mass_matrix(c) for c in robot.configuration(q)]
        rho = _coupling_of(Ms, np.max([np.diag(M) for M in Ms], axis=0))
        scored.append((rho, len(scored), traj))
    scored.sort(key=lambda x: (x[0], x[1]))
    return [traj for _, _, traj in scored]


def _center_candidates(robot, *, draws: int = 256, seed: int = 0, spread: float = 0.5):
    lo, hi = robot.angle_limits()
    finite = np.isfinite(lo) & np.isfinite(hi)
    lo0, hi0 = np.where(finite, lo, -np.pi / 2), np.where(finite, hi, np.pi / 2)
    mid, half = (lo0 + hi0) / 2, (hi0 - lo0) / 2
    rng = np.random.default_rng(seed)
    return np.vstack([mid, mid + spread * half * rng.uniform(-1.0, 1.0, (draws, robot.nv))])


def conditioned_center(
    robot: Robot, *, draws: int = 256, seed: int = 0, spread: float = 0.5
) -> np.ndarray:
    """A configuration where independent joint control works well, to centre a reference on.

    Among ``draws`` seeded configurations, uniform within the middle ``spread`` of each finite
    range (within ``+-spread * pi/2`` of 0 for joints without limits) plus the middle itself,
    the one with the smallest ``rho = lambda_max(D^1/2 M(q)^-1 D^1/2)``, ``D = diag M(q)``.
    ``rho`` is how much faster than its diagonal-inertia rate the fastest mode of a diagonal
    feedback ``K2 = lambda D`` decays (1 for decoupled joints); near configurations where two
    joint axes line up it grows without bound, and the gains a sampled controller can use
    shrink with it (see :func:`rbfnn.defaults.default_gains`).

    Parameters
    ----------
    robot : Robot
    draws : int
        Number of random candidates.
    seed : int
        Seed of the candidates.
    spread : float
        Fraction of each half-range the candidates span, in ``(0, 1]``.

    Returns
    -------
    numpy.ndarray, shape (nv,)
        Joint coordinates, rad (or m).
    """
    cands = _center_candidates(robot, draws=draws, seed=seed, spread=spread)
    rho = [_coupling(robot, q) for q in cands]
    return cands[int(np.argmin(rho))].copy()


def _center(robot, center, finite, lo, hi, lo_m, hi_m) -> np.ndarray:
    if isinstance(center, str):
        if center == "middle":
            return np.where(
                finite, (np.where(finite, lo, 0.0) + np.where(finite, hi, 0.0)) / 2, 0.0
            )
        if center == "neutral":
            return np.clip(robot.angles(robot.neutral()), lo_m, hi_m)
        raise ParameterError(
            "The 'center' parameter of FourierTrajectory.random must be 'conditioned', 'middle', "
            f"'neutral' or an array of {robot.nv} joint coordinates. Got {center!r} instead."
        )
    c = np.asarray(center, dtype=float)
    if c.shape != (robot.nv,) or not np.all(np.isfinite(c)):
        raise ParameterError(
            "The 'center' parameter of FourierTrajectory.random must be an array of "
            f"{robot.nv} joint coordinates. Got shape {c.shape} instead."
        )
    out = (c < lo_m) | (c > hi_m)
    if out.any():
        i = int(np.argmax(out))
        raise ParameterError(
            "The 'center' parameter of FourierTrajectory.random must lie inside the limits "
            f"less the margin; joint '{robot.velocity_joint(i)}' has {c[i]:.4g} outside "
            f"[{lo_m[i]:.4g}, {hi_m[i]:.4g}]."
        )
    return c.copy()
