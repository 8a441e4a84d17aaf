"""References that never repeat: Fourier series with incommensurate frequencies.

``q(t) = c + sum_k a_k sin(w_k t) + b_k cos(w_k t)`` with frequencies whose ratios are
irrational, so that the motion never comes back to where it was: a task with no period, the
paper's "future work". Each component ``k`` traces a closed curve over the joints, and their sum
winds densely over the torus those curves span.

:meth:`QuasiPeriodicTrajectory.random` draws seeded families. A family (``family``) fixes the
centre and each component's curve, drawn as :meth:`~rbfnn.trajectories.FourierTrajectory.random`
draws its harmonics; a member (``seed``) shifts each component's phase. Members are different
motions in time, none of which repeats, over the same torus: different tasks in one region of
the arm's state space, of which a network can learn some and be run on another. Every member
stays inside the arm's limits for all time, not only over a sampled stretch: the position, speed
and acceleration can reach at most the sums of the components' amplitudes (times ``w_k`` and
``w_k^2``), and those sums are what is scaled into the limits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from rbfnn.errors import TrajectoryError
from rbfnn.validation import check_int

from .base import PeriodicTrajectory, _check_period, _finite_array
from .effort import within_effort
from .fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD, FourierTrajectory, sinusoid_sum
from .limits import check_limits, check_margin, joint_limits

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["QuasiPeriodicTrajectory", "incommensurate_frequencies", "DEFAULT_SPAN"]

#: Seconds over which a random member's torque is checked against the effort limits (its
#: position, speed and acceleration are bounded for all time).
DEFAULT_SPAN = 600.0

#: The metrics window of a reference with no period: this many periods of its slowest component.
WINDOW_PERIODS = 5


def incommensurate_frequencies(base_period: float, harmonics: int) -> np.ndarray:
    """``w_k = (2 pi / T) (k + (k - 1) (sqrt 2 - 1) / 4)``, rad/s, ``k = 1 .. H``.

    Each ``w_k / w_1`` is ``k`` plus an irrational shift, so no two components share a common
    period and their sum never repeats; the shifts are small, so the spectrum stays that of a
    ``H``-harmonic reference of period ``T``.
    """
    k = np.arange(1, int(harmonics) + 1, dtype=float)
    return (2 * np.pi / base_period) * (k + (k - 1) * (np.sqrt(2.0) - 1.0) / 4.0)


class QuasiPeriodicTrajectory(PeriodicTrajectory):
    """A sum of sinusoids with incommensurate frequencies on every joint.

    Parameters
    ----------
    offset, sin_coeffs, cos_coeffs : array_like
        As for :class:`~rbfnn.trajectories.FourierTrajectory`; row ``k - 1`` of the
        coefficients is the component of frequency ``w_k``.
    frequencies : array_like, shape (H,)
        ``w_k``, rad/s.
    span : float
        How long the reference is meant to run, s. It never repeats; ``period`` is this span,
        which is what the code that samples a reference "over a period" (the limit checks, a
        K-means over ``Z_d``) then covers.

    Attributes
    ----------
    period : float
        ``span``, s.
    window : float
        The metrics window: :data:`WINDOW_PERIODS` periods of the slowest component, s.
    """

    repeats = False

    def __init__(
        self,
        offset: ArrayLike,
        sin_coeffs: ArrayLike,
        cos_coeffs: ArrayLike,
        frequencies: ArrayLike,
        span: float = DEFAULT_SPAN,
    ) -> None:
        owner = "QuasiPeriodicTrajectory"
        self.offset = np.atleast_1d(_finite_array(offset, "offset", owner, ndim=1)).copy()
        self.n = self.offset.size
        w = np.atleast_1d(_finite_array(frequencies, "frequencies", owner, ndim=1)).copy()
        a = np.asarray(_finite_array(sin_coeffs, "sin_coeffs", owner, ndim=2), dtype=float)
        b = np.asarray(_finite_array(cos_coeffs, "cos_coeffs", owner, ndim=2), dtype=float)
        if a.shape != (w.size, self.n) or b.shape != a.shape:
            raise TrajectoryError(
                f"The coefficients of {owner} must have shape (H, n) = ({w.size}, {self.n}), one "
                f"row per frequency. Got {a.shape} and {b.shape} instead."
            )
        if not np.all(w > 0):
            raise TrajectoryError(
                f"The 'frequencies' parameter of {owner} must be positive (rad/s). Got "
                f"{w.tolist()} instead."
            )
        self.sin_coeffs, self.cos_coeffs, self.frequencies = a, b, w
        self.harmonics = w.size
        self.period = _check_period(span, "span", owner)

    @property
    def window(self) -> float:
        return WINDOW_PERIODS * 2 * np.pi / float(self.frequencies.min())

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = self.frequencies
        phase = np.mod(t[:, None] * w[None, :], 2 * np.pi)
        return sinusoid_sum(phase, w, self.offset, self.sin_coeffs, self.cos_coeffs)

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The largest position excursion from ``offset``, speed and acceleration each joint
        can ever reach: ``sum_k A_k``, ``sum_k w_k A_k``, ``sum_k w_k^2 A_k`` with
        ``A_k = sqrt(a_k^2 + b_k^2)``; each (n,)."""
        A = np.hypot(self.sin_coeffs, self.cos_coeffs)
        w = self.frequencies[:, None]
        return A.sum(axis=0), (w * A).sum(axis=0), (w * w * A).sum(axis=0)

    def scaled(self, s: float) -> QuasiPeriodicTrajectory:
        """This reference with its excursion about ``offset`` times ``s`` (0: the centre alone)."""
        return type(self)(self.offset, s * self.sin_coeffs, s * self.cos_coeffs, self.frequencies,
                          self.period)  # fmt: skip

    def check_periodic(self, **kwargs) -> None:
        raise TrajectoryError("A QuasiPeriodicTrajectory has no period: it never repeats.")

    @classmethod
    def random(
        cls,
        robot: Robot,
        seed: int = 0,
        *,
        family: int = 0,
        base_period: float = DEFAULT_PERIOD,
        harmonics: int = DEFAULT_HARMONICS,
        span: float = DEFAULT_SPAN,
        margin: float = 0.1,
        max_amplitude: float = 1.0,
        acceleration_limit: ArrayLike | None = None,
        effort: bool = True,
        center: str | ArrayLike = "conditioned",
    ) -> QuasiPeriodicTrajectory:
        """Member ``seed`` of family ``family``, inside the arm's limits for all time.

        The family's centre and components are those of ``FourierTrajectory.random(robot,
        base_period, harmonics, family, center=center)``, with the frequencies of
        :func:`incommensurate_frequencies`; each joint is scaled so that the sums of
        :meth:`bounds` fit ``[lower + margin range, upper - margin range]``, ``max_amplitude``,
        and ``(1 - margin)`` times the velocity and acceleration limits; with ``effort``, the
        whole family is scaled down until the torque its phase-0 member needs over ``span``
        (RNEA at 20 samples a second) stays within ``(1 - margin)`` times the effort limits
        (:func:`~rbfnn.trajectories.effort.within_effort`, as for a Fourier reference: if the
        arm cannot even hold the centre, a warning says so and the amplitude is left as the
        other limits set it). Member ``seed`` then has each component's phase shifted by a
        seeded uniform angle (member 0 of every family: no shift), which leaves every bound as
        it is.

        Raises
        ------
        rbfnn.errors.ParameterError
            Bad ``seed``, ``harmonics``, ``margin`` or ``max_amplitude``.
        """
        owner = "QuasiPeriodicTrajectory.random"
        check_int(seed, "seed", owner, minimum=0)
        check_int(family, "family", owner, minimum=0)
        check_int(harmonics, "harmonics", owner)
        span = _check_period(span, "span", owner)
        margin = check_margin(margin, owner)
        base = FourierTrajectory.random(
            robot, base_period, harmonics, family, margin=margin, max_amplitude=max_amplitude,
            acceleration_limit=acceleration_limit, effort=False, center=center,
        )  # fmt: skip
        w = incommensurate_frequencies(base_period, harmonics)
        unit = cls(base.offset, base.sin_coeffs, base.cos_coeffs, w, span)
        pos, vel, acc = unit.bounds()
        lim = joint_limits(robot, acceleration_limit)
        lo, hi = lim["position"]
        finite = np.isfinite(lo) & np.isfinite(hi)
        c = base.offset
        rng_ = np.where(finite, hi - lo, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.nanmin(
                np.vstack(
                    [
                        np.where(finite, (hi - margin * rng_ - c) / pos, np.inf),
                        np.where(finite, (c - lo - margin * rng_) / pos, np.inf),
                        max_amplitude / pos,
                        (1 - margin) * lim["velocity"] / vel,
                        (1 - margin) * lim["acceleration"] / acc,
                    ]
                ),
                axis=0,
            )
        scale = 0.999 * np.where(np.isfinite(scale), scale, 0.0)
        traj = cls(c, unit.sin_coeffs * scale, unit.cos_coeffs * scale, w, span)
        if effort:
            traj = within_effort(robot, traj, 1.0 - margin, int(20 * span) + 1)
        if seed:
            phi = np.random.default_rng([family, seed]).uniform(0, 2 * np.pi, harmonics)[:, None]
            a, b = traj.sin_coeffs, traj.cos_coeffs  # sin(w t + phi) = sin cos phi + cos sin phi
            traj = cls(c, a * np.cos(phi) - b * np.sin(phi), a * np.sin(phi) + b * np.cos(phi),
                       w, span)  # fmt: skip
        check_limits(traj, robot, margin=margin, acceleration_limit=acceleration_limit)
        return traj

    def __repr__(self) -> str:
        w = ", ".join(f"{x:.4g}" for x in self.frequencies)
        return f"QuasiPeriodicTrajectory(n={self.n}, frequencies=[{w}] rad/s, span={self.period:g})"
