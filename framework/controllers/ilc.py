"""Iterative learning (repetitive) control of the torque, period by period.

``tau = K2 e2 + u_j(t)``: the PD family's feedback plus a feedforward ``u_j`` that is a table
of one period of torques per joint, learned once per period from the feedback torque of the
period just run:

    u_{j+1}(phi) = Q[ u_j(phi) + L K2 e2_j(phi + advance) ],

with ``phi`` the phase in the period, ``L`` the learning gain, ``advance`` a phase advance of a
few ticks (the feedback acts on the error a tick late, and the plant lags the torque), and
``Q`` a zero-phase low-pass filter on the period (the Q-filter). It knows nothing of the arm: it
learns whatever repeats, but only what the table resolves (one sample per control tick) and
what the filter passes.

Learning from ``K2 e2``, the torque the feedback had to add, makes ``L = 1`` the update that
would cancel the error at once if the plant answered the torque without lag; at the
frequencies where it lags, ``L K2 e2`` is a phase-shifted fraction of what was needed, and the
Q-filter removes the frequencies where that would amplify. For a joint that the feedback
stiffens to ``M e2' + K2 e2 = du``, the update's error ratio from one period to the next is
``|Q| |1 - L K2 / (K2 + i w M)|``, below 1 at every frequency for ``0 < L <= 1``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..validation import check_flag, check_int, check_positive_scalar, fmt
from .base import PDController, check_state_keys, state_array
from .law import pd_feedback

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["ILC", "q_filter"]


def q_filter(n: int, period: float, cutoff: float, order: int = 2) -> np.ndarray:
    """The Q-filter's gain at the ``n // 2 + 1`` frequencies of a period's real FFT.

    ``|Q(f)| = 1 / sqrt(1 + (f / cutoff)^(2 order))`` squared, a Butterworth magnitude applied
    forwards and backwards: real, hence zero-phase, and periodic (the table is filtered as the
    circular signal it is).

    Parameters
    ----------
    n : int
        Samples per period.
    period : float
        s.
    cutoff : float
        Hz.
    order : int

    Returns
    -------
    numpy.ndarray, shape (n // 2 + 1,)
    """
    f = np.fft.rfftfreq(n, d=period / n)
    return 1.0 / (1.0 + (f / cutoff) ** (2 * order))


class ILC(PDController):
    """Iterative learning control of the feedforward torque, one period at a time.

    Parameters
    ----------
    K1, K2 : see :class:`~rbfnn.controllers.base.PDController`
    gain : float
        Learning gain ``L`` in (0, 1]: the share of the period's feedback torque added to the
        table.
    cutoff : float or "auto"
        Q-filter cutoff, Hz. ``"auto"``: the feedback's slowest decay rate along the reference,
        ``min_i K2_i / max_t M_ii(q_d(t))``, in Hz (``rate / 2 pi``): above it the feedback no
        longer stiffens the joint, the plant's answer lags by up to 90 degrees, and learning
        there would amplify. With the default gains that is about 8 Hz, twenty or more
        harmonics of a 2 pi s reference.
    advance : int
        Phase advance, in ticks: the feedback torque ``advance`` ticks later in the last period
        teaches the table at this tick.
    order : int
        Order of the Butterworth magnitude of the Q-filter.
    guard : bool
        Let the learning guard act where a joint's measured error rises above its best period
        (:mod:`rbfnn.controllers.guard`).

    Attributes
    ----------
    table_ : numpy.ndarray, shape (nv, N)
        One period of feedforward torque per joint, N m, ``N = round(T / dt)`` samples at the
        phases ``k T / N``.
    periods_ : int
        Periods learned so far.
    cutoff_ : float
        Hz.

    Notes
    -----
    The table has ``N = round(T / dt)`` samples, evenly spaced over the period. When ``T / dt``
    is an integer (for example a 2 pi s reference at a rate of 1000 / (2 pi) kHz) sample ``k`` is
    the tick ``k`` of each period. When it is not (a 2 pi s reference at 1 kHz: 6283.19 ticks),
    the feedforward of a tick is read at its own phase, linearly between the two nearest
    samples, and the period's feedback torques are resampled the same way onto the table's
    phases before the update: the period slips against the ticks by the fraction, and the
    phases keep track of it. A control period longer than a tenth of the reference's period
    gives a table too coarse to learn from and is refused.
    """

    name = "ilc"
    learns = True

    def __init__(
        self,
        K1: Any = "auto",
        K2: Any = "auto",
        *,
        gain: float = 0.5,
        cutoff: Any = "auto",
        advance: int = 2,
        order: int = 2,
        guard: bool = True,
    ) -> None:
        super().__init__(K1, K2)
        owner = "ILC"
        self.guard = check_flag(guard, "guard", owner)
        g = check_positive_scalar(gain, "gain", owner)
        if g > 1:
            raise ParameterError(
                f"The 'gain' parameter of ILC must be in (0, 1] (the share of the feedback "
                f"torque learned per period). Got {fmt(gain)} instead."
            )
        self.gain = g
        if not (isinstance(cutoff, str) and cutoff == "auto"):
            cutoff = check_positive_scalar(cutoff, "cutoff", owner)
        self.cutoff = cutoff
        self.advance = check_int(advance, "advance", owner, minimum=0)
        self.order = check_int(order, "order", owner)

    def _setup(self, robot: Robot, trajectory: PeriodicTrajectory, dt: float) -> None:
        super()._setup(robot, trajectory, dt)
        from ..defaults import feedback_rate

        T = float(trajectory.period)
        ratio = T / dt
        if ratio < 10:
            raise ParameterError(
                f"ILC needs at least 10 control ticks per period of the reference; the period "
                f"is {T:g} s and the control period {dt:g} s ({ratio:.3g} ticks)."
            )
        self.n_ = int(round(ratio))
        self._h = T / self.n_  # the table's phase step, s
        self._period = T
        if isinstance(self.cutoff, str):
            rate = feedback_rate(robot, trajectory, self.K2_)
            self.cutoff_ = rate / (2 * np.pi)
        else:
            self.cutoff_ = float(self.cutoff)
        self._q = q_filter(self.n_, T, self.cutoff_, self.order)

    def reset(self) -> None:
        nv, n = self.robot_.nv, self.n_
        self.table_ = np.zeros((nv, n))
        self.periods_ = 0
        # The period being run: its ticks' phases and feedback torques (a period holds at most
        # n + 1 ticks when T / dt is not an integer).
        self._phases = np.empty(n + 2)
        self._torques = np.empty((n + 2, nv))
        self._count = 0
        self._last = -1

    def features(self, t, q_d, v_d, a_d):
        """Per tick: its period number, and its phase in table samples, (K, 2)."""
        cycle, rem = np.divmod(np.asarray(t, dtype=float), self._period)
        return np.stack((cycle, rem / self._h), axis=1)

    def step(self, e, de, q, v, feat):
        cycle, phase = int(feat[0]), feat[1]
        if cycle != self._last:
            if self._count > 1:
                self._learn()
            self._count = 0
            self._last = cycle
        n = self.n_
        i = int(phase)
        w = phase - i
        table = self.table_
        ff = (1.0 - w) * table[:, i % n] + w * table[:, (i + 1) % n]
        e2, fb = pd_feedback(e, de, self.K1_, self.K2_)
        taught = self.K2_ * self.learning_error(e2, e, de) if self.guarded_ else fb
        c = self._count
        if c == len(self._phases):  # more ticks in a period than it has (a loop of one's own)
            self._phases = np.resize(self._phases, 2 * c)
            self._torques = np.resize(self._torques, (2 * c, len(fb)))
        self._phases[c] = phase
        self._torques[c] = taught
        self._count = c + 1
        return fb, ff

    def _learn(self) -> None:
        """The update of the table from the period just run (once per period)."""
        n, c = self.n_, self._count
        phases, fb = self._phases[:c], self._torques[:c].T  # (K,), (nv, K)
        grid = np.arange(n, dtype=float) + self.advance
        # The period's feedback torque at the table's phases shifted by the advance, read as
        # the periodic signal it is.
        sampled = np.array([np.interp(grid, phases, row, period=n) for row in fb])
        update = self.table_ + self.gain * sampled
        self.table_ = np.fft.irfft(np.fft.rfft(update, axis=1) * self._q, n=n, axis=1)
        self.periods_ += 1

    def state(self) -> dict[str, np.ndarray]:
        return {"table": self.table_.copy()}

    def snapshot(self) -> dict[str, np.ndarray]:
        """The table's RMS per joint (N m), and the periods learned: a whole table per snapshot
        would be a period of torques each."""
        rms = np.sqrt(np.mean(self.table_**2, axis=1))
        return {"table_rms": rms, "periods": np.array(self.periods_)}

    def _retuned(self, old_K2, model, plan):
        if isinstance(self.cutoff, str):  # the Q-filter follows the new feedback's rate
            from ..defaults import feedback_rate

            self.cutoff_ = feedback_rate(model, self.trajectory_, self.K2_) / (2 * np.pi)
            self._q = q_filter(self.n_, self._period, self.cutoff_, self.order)

    def restore_learning(self, state: dict[str, np.ndarray], joints: list[int]) -> None:
        """Restore the table rows of ``joints`` to those of ``state`` (:meth:`state`)."""
        self.table_[joints] = state["table"][joints]

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        check_state_keys("ILC", state, ("table",))
        if "table" in state:
            self.table_ = state_array("ILC", "table", state["table"], self.table_.shape)
