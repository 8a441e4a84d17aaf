"""The guard of a learning controller: learning that cannot run away.

A learning controller (RBFNN, ILC, Slotine-Li) adapts its feedforward from the error it
measures. Where the arm's true inertia is many times its model's (a rotor the URDF does not
carry), the feedback's answer to the learned torque lags by more than 90 degrees at the
reference's higher harmonics, and the learning pumps the error up instead of down
(:mod:`rbfnn.defaults`, "The learning guard"). :class:`LearningGuard`

1. checks, every second of the first period and at its end, the joints' rotor inertia that the
   loop's response shows (an ``estimator`` the engine gives it, :mod:`rbfnn.engine.response`),
   and where it breaks the rule the gains were made by, retunes the controller's gains to that
   arm
   (:meth:`~rbfnn.controllers.base.PDController.retune`);
2. watches each joint's error period by period, as the controller measures it, and when a
   joint's error rises clearly above its best period, restores what the controller learned on
   that joint to the state that best period started from and makes that joint's learning
   safer: its learning corner ``lambda`` (the learning error is ``e1' + lambda e1``) to the
   floor of :func:`~rbfnn.defaults.learning_corner_floor`; then lower corners and rates by
   :data:`~rbfnn.defaults.GUARD_STEP`; and as the last resort it stops that joint's learning
   where its best period left it;
3. looks, every :data:`~rbfnn.defaults.GUARD_EARLY` s within a period, for a runaway: a
   joint whose measured error since the last look exceeds
   :data:`~rbfnn.defaults.GUARD_RUNAWAY` times its best period's MATE takes the same step of
   2. at once, without waiting for the period's end (an estimate that drifts on noisy
   velocity crosses into instability within a second, and diverges before a period ends); a
   joint it acted on in the last two periods is held, as at a period's end.

The guard is fed blocks of measured position errors (:meth:`LearningGuard.observe`), off the
tick path: the simulation engine feeds it at the end of each chunk of ticks, and a wall-clock
runtime may feed it from its own thread. It changes the controller only through
:meth:`~rbfnn.controllers.base.PDController.restore_learning` and the controller's ``lam_`` and
``learn_scale_`` arrays.
"""

from __future__ import annotations

from contextlib import AbstractContextManager, nullcontext
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..defaults import (
    GUARD_CHECKS,
    GUARD_EARLY,
    GUARD_NOISE,
    GUARD_RANGE,
    GUARD_RATE_STEPS,
    GUARD_RISE,
    GUARD_RUNAWAY,
    GUARD_SHARE,
    GUARD_SIGMAS,
    GUARD_STEP,
    default_gains,
    learning_corner_floor,
    peak_inertia,
)
from .base import _is_auto

if TYPE_CHECKING:
    from collections.abc import Callable

    from .base import PDController

    #: ``estimator(k0, k1) -> (armature, std, excited)``, each (nv,), from ticks [k0, k1).
    Estimator = Callable[[int, int], tuple[np.ndarray, np.ndarray, np.ndarray] | None]

__all__ = ["GuardEvent", "LearningGuard", "make_guard"]


@dataclass(frozen=True)
class GuardEvent:
    """One action of the guard.

    Attributes
    ----------
    t : float
        When it acted, s (the end of the block in which the rise was seen).
    joint : str
        The joint (its velocity DOF's joint name).
    index : int
        Its velocity index.
    action : str
        ``"retune"`` (the loop's response showed more rotor inertia than the gains were made
        for, and the gains were retuned to it), ``"corner"`` (the learning corner was
        lowered), ``"rate"`` (past the corner's floor: the corner and the learning rate were
        lowered) or ``"stop"`` (its learning stopped); the last three first restore the
        joint's learned state to the one its best period started from.
    mate : float
        The measured MATE of the period that rose, rad (m).
    best : float
        The joint's best period's measured MATE, rad (m).
    period : int
        The period that rose (0-based).
    corner : float
        The learning corner after the action, 1/s.
    scale : float
        The learning rate's factor after the action (1: the controller's own rate).
    armature : float or None
        ``"retune"``: the joint's rotor inertia as the loop's response shows it, kg m^2 (kg).
    gain : float or None
        ``"retune"``: the joint's ``K2`` after it, N m s/rad (N s/m).
    runaway : bool
        It acted within the period, on a runaway (``mate`` is then the largest measured error
        since the guard's last look), not at the period's end.
    """

    t: float
    joint: str
    index: int
    action: str
    mate: float
    best: float
    period: int
    corner: float
    scale: float
    armature: float | None = None
    gain: float | None = None
    runaway: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def describe(self) -> str:
        """One line: when, which joint, what it did."""
        if self.action == "retune":
            return (
                f"t = {self.t:.1f} s, {self.joint}: the loop's response shows "
                f"{self.armature:.3g} kg m^2 of rotor inertia, past what the gains were made for; "
                "gains retuned to it "
                f"(K2 {self.gain:.3g}, K1 and learning corner {self.corner:.3g} 1/s)"
            )
        what = {
            "corner": f"learning corner lowered to {self.corner:.3g} 1/s",
            "rate": f"learning corner lowered to {self.corner:.3g} 1/s and learning rate to "
            f"{self.scale:.3g} of its own",
            "stop": "stopped learning on this joint",
        }[self.action]
        if self.runaway:
            seen = (
                f"its measured error reached {self.mate:.3g} within period {self.period + 1}, "
                f"past {GUARD_RUNAWAY:g} times its best period's MATE {self.best:.3g}"
            )
        else:
            seen = (
                f"period {self.period + 1}'s measured MATE {self.mate:.3g} rose above "
                f"{GUARD_RISE:g} times its best {self.best:.3g}"
            )
        restored = "restored its best period's learning"
        return f"t = {self.t:.1f} s, {self.joint}: {seen}; {restored}, {what}"


class LearningGuard:
    """Watches one learning controller's measured error, period by period (see module notes).

    Parameters
    ----------
    ctrl : PDController
        Set up (its ``lam_`` and ``learn_scale_`` exist), with ``learns = True``.
    period_ticks : float
        Control ticks per period of the reference (``T / dt``, not necessarily whole).
    dt : float
        Control period, s.
    floor : numpy.ndarray, shape (nv,)
        The lowest learning corner per joint, 1/s (:func:`rbfnn.defaults.learning_corner_floor`).
    names : list of str
        The joint of each velocity DOF, for the events.
    peak : numpy.ndarray, shape (nv,), optional
        The model's largest inertia per joint along the reference (None: no response checks).
    estimator : callable, optional
        The loop's response fit (:func:`make_guard`).
    end : float
        The run's tick count.
    unlocked : callable
        A context for the work of a response check that reads the records and plans a retune
        but changes nothing of the controller: the fit and the default gains take tenths of a
        second, and a wall-clock loop (:mod:`rbfnn.realtime.watch`) runs them outside the lock
        its tick holds around the controller's step.

    Attributes
    ----------
    events_ : list of GuardEvent
    by_period_ : list of numpy.ndarray, shape (nv,)
        Each full period's measured MATE.
    """

    def __init__(
        self,
        ctrl: PDController,
        period_ticks: float,
        dt: float,
        floor: np.ndarray,
        names: list[str],
        *,
        peak: np.ndarray | None = None,
        estimator: Estimator | None = None,
        end: float = np.inf,
        unlocked: Callable[[], AbstractContextManager] = nullcontext,
    ) -> None:
        self.ctrl = ctrl
        self.unlocked = unlocked
        #: The model's largest inertia per joint along the reference, and the arm's as the
        #: response checks found it (their rotor inertia beyond the model's, ``extra``).
        self.model_peak = None if peak is None else np.asarray(peak, dtype=float)
        self.peak = self.model_peak
        self.extra = np.zeros(len(floor))
        self.estimator = estimator
        self._checks = 0  # of the loop's response (at most GUARD_CHECKS)
        self._unsure = np.ones(len(floor), dtype=bool)  # joints whose rotor no check knows
        self.period_ticks = float(period_ticks)
        self.dt = float(dt)
        #: The tick of the next early check of the loop's response (None: none left): every
        #: :data:`~rbfnn.defaults.GUARD_EARLY` s of the first period, while some joint's rotor
        #: is not yet known (on a light arm a wide lattice's learning pumps a rotor 1000
        #: times its inertia up within the first period). The engine ends a chunk there.
        self._spacing = max(1, int(round(GUARD_EARLY / self.dt)))
        #: The run's tick count, where it is known: a check at its end has no tick left to act
        #: on, and is not made.
        self.end = end
        self.early: int | None = None
        if estimator is not None and self._spacing < period_ticks:
            self.early = self._spacing
        #: The tick of the next look for a runaway (every ``_spacing`` ticks; the engine ends a
        #: chunk there), and the largest measured error per joint since the last look.
        self.look = self._spacing
        self._window = np.zeros(len(floor))
        self.floor = np.asarray(floor, dtype=float)
        self.names = list(names)
        nv = len(self.floor)
        self.events_: list[GuardEvent] = []
        self.by_period_: list[np.ndarray] = []
        self._period = 0
        self._next = int(round(self.period_ticks))  # first tick of the next period
        self._max = np.zeros(nv)
        self._sq = np.zeros(nv)  # sum of squared tick-to-tick changes of the error
        self._n = 0
        self._last: np.ndarray | None = None
        self._best = np.full(nv, np.inf)
        self._best_state: list[dict[str, np.ndarray] | None] = [None] * nv
        self._hold = np.zeros(nv, dtype=int)  # periods to skip after an action
        self._rate_steps = np.zeros(nv, dtype=int)
        self._stopped = np.zeros(nv, dtype=bool)
        self._initial = ctrl.state()  # what it knew before the run
        # The learned state at each period's end, kept by the tick loop (:meth:`keep`) until
        # :meth:`observe` closes that period.
        self._kept: dict[int, dict[str, np.ndarray]] = {}
        self.due = self._next
        self._start_state: dict[str, np.ndarray] | None = self._initial

    def keep(self, state: dict[str, np.ndarray]) -> None:
        """The controller's learned state (:meth:`~rbfnn.controllers.Controller.state`) at tick
        :attr:`due`, the first of a period: what the period just ended leaves, which the guard
        restores if a later period rises above it. The tick loop calls this at that tick and
        :attr:`due` moves to the next period's end."""
        self._kept[self.due] = state
        self.due = int(round((len(self._kept) + self._period + 1) * self.period_ticks))
        if self.due <= max(self._kept):
            self.due = max(self._kept) + 1

    def observe(self, e: np.ndarray, k0: int) -> list[GuardEvent]:
        """Take the measured position errors of ticks ``k0 .. k0 + len(e) - 1``.

        Parameters
        ----------
        e : numpy.ndarray, shape (K, nv)
            ``q_d - q`` as the controller measured it, rad (m), consecutive with the ticks
            given before.
        k0 : int
            The first tick's index.

        Returns
        -------
        list of GuardEvent
            What the guard did on the periods that ended in this block (most blocks: none).
        """
        out: list[GuardEvent] = []
        e = np.asarray(e, dtype=float)
        lo, stop = 0, len(e)
        while lo < stop:
            hi = min(stop, self._next - k0, max(self.look - k0, lo))
            if self.early is not None:
                hi = min(hi, max(self.early - k0, lo))
            if hi > lo:
                self._take(e[lo:hi])
            lo = max(lo, hi)
            if k0 + lo >= self.look:
                if self.look < self._next:  # a period's end has its own rule
                    out.extend(self._runaway())
                self._window[:] = 0.0
                self.look += self._spacing
            if self.early is not None and self.early >= self.end:
                self.early = None  # no tick left to act on
            if self.early is not None and k0 + lo >= self.early:
                t = (k0 + stop) * self.dt
                out.extend(self._check_response(t, 0, self.early, self._max.copy()))
                nxt = self.early + self._spacing
                self.early = nxt if self._unsure.any() and nxt < self._next else None
            if k0 + lo >= self._next:
                out.extend(self._close((k0 + stop) * self.dt))
                self._start_state = self._kept.pop(self._next, None)
                self._period += 1
                self._next = int(round((self._period + 1) * self.period_ticks))
        return out

    def _take(self, block: np.ndarray) -> None:
        if not np.isfinite(block).all():
            return  # a diverged run: the engine stops it
        peak = np.abs(block).max(axis=0)
        np.maximum(self._max, peak, out=self._max)
        np.maximum(self._window, peak, out=self._window)
        first = block[0] if self._last is None else self._last
        diff = np.diff(block, axis=0, prepend=first[None])
        self._sq += np.einsum("ij,ij->j", diff, diff)
        self._n += len(block)
        self._last = block[-1].copy()

    def _close(self, t: float) -> list[GuardEvent]:
        """The period just ended: compare each joint with its best, and act where it rose.

        The state a best period is remembered by is the one it started from: the learned
        state at a period's end already holds what the next period's error answers to."""
        kept = self._start_state
        mate = self._max.copy()
        # The measurement's own tick-to-tick scatter (quantization, noise): a rise smaller
        # than a few of it is not a rise.
        noise = GUARD_NOISE * np.sqrt(self._sq / max(self._n, 1))
        self._max[:] = 0.0
        self._sq[:] = 0.0
        self._n = 0
        self.by_period_.append(mate)
        events = []
        ctrl = self.ctrl
        if self._period == 0 and self._next < self.end:  # with ticks left to act on
            events += self._check_response(t, 0, self._next, mate)
        for i in range(len(mate)):
            if self._hold[i] > 0:
                self._hold[i] -= 1
                continue
            if self._period == 0:
                # The first period starts at the reference with no error and holds the
                # feedback's settling: it is no period to compare with.
                continue
            if mate[i] < self._best[i]:
                self._best[i] = mate[i]
                self._best_state[i] = ctrl.state() if kept is None else kept
                continue
            if self._stopped[i] or mate[i] <= GUARD_RISE * self._best[i] + noise[i]:
                continue
            if self._checks < GUARD_CHECKS:
                k0 = int(round(self._period * self.period_ticks))
                retuned = self._check_response(t, k0, self._next, mate)
                if retuned:
                    for j in {ev.index for ev in retuned} | {i}:
                        if self._best_state[j] is not None:
                            ctrl.restore_learning(self._best_state[j], [j])
                    events += retuned
                    break
            events.append(self._act(i, t, mate[i]))
        return events

    def _runaway(self) -> list[GuardEvent]:
        """The look at tick :attr:`look`: act at once on each joint whose measured error since
        the last look exceeds :data:`~rbfnn.defaults.GUARD_RUNAWAY` times its best period's
        MATE (plus the noise allowance of the period so far)."""
        noise = GUARD_NOISE * np.sqrt(self._sq / max(self._n, 1))
        # A joint the guard acted on is held as at a period's end: its error then holds the
        # transient back to the restored learning, which is no runaway.
        over = (
            ~self._stopped
            & np.isfinite(self._best)
            & (self._hold == 0)
            & (self._window > GUARD_RUNAWAY * self._best + noise)
        )
        return [
            self._act(int(i), self.look * self.dt, float(self._window[i]), True)
            for i in np.flatnonzero(over)
        ]

    def _check_response(self, t: float, k0: int, k1: int, mate: np.ndarray) -> list[GuardEvent]:
        """The joints' rotor inertia over ticks ``[k0, k1)`` (whose measured MATE is ``mate``,
        per joint), from what the controller
        measured and commanded (``estimator``); where it breaks the rule the gains were made
        by, the controller's gains are retuned to the arm it shows (see
        :mod:`rbfnn.defaults`, "The learning guard")."""
        if self.estimator is None or self.model_peak is None:
            return []
        self._checks += 1
        with self.unlocked():
            planned = self._plan_retune(k0, k1)
        if planned is None:
            return []
        broken, armature, extra, model, K1, K2, corner, inertia, floor, plan = planned
        ctrl = self.ctrl
        ctrl.retune(K1, K2, model, plan)
        ctrl.lam_[:] = corner
        ctrl.guarded_ = bool((corner < ctrl.K1_).any())
        self.extra = extra
        self.peak = inertia
        self.floor = floor
        before = np.where(np.isfinite(self._best), self._best, mate)
        # The error's level moves with the gains: every joint's best starts again.
        self._best[:] = np.inf
        self._hold[:] = 1
        events = []
        for i in np.flatnonzero(broken):
            ev = GuardEvent(
                t=float(t), joint=self.names[i], index=int(i), action="retune",
                mate=float(mate[i]), best=float(before[i]),
                period=self._period, corner=float(ctrl.lam_[i]),
                scale=float(ctrl.learn_scale_[i]), armature=float(armature[i]),
                gain=float(ctrl.K2_[i]),
            )  # fmt: skip
            events.append(ev)
        self.events_.extend(events)
        return events

    def _plan_retune(self, k0: int, k1: int):
        """What :meth:`_check_response` does to the controller, computed without changing it
        (the fit and the default gains take tenths of a second: a wall-clock loop runs this
        outside the controller's lock); None where the response breaks no rule."""
        est = self.estimator(k0, k1)
        if est is None:
            return None
        armature, std, excited = (np.asarray(x) for x in est)
        # Known: excited, and to a tenth of the model's inertia (or better).
        self._unsure &= ~(excited.astype(bool) & (std < 0.1 * self.model_peak))
        ctrl = self.ctrl
        robot = ctrl.robot_
        extra = armature - np.asarray(robot.model.armature, dtype=float)
        # A rotor that matters: clear of its uncertainty, and a share of the joint's inertia
        # (the default gains keep a factor of 2 on it; a sampled run's fit has a small bias).
        sure = (
            excited.astype(bool)
            & (extra > GUARD_SIGMAS * std)
            & (extra > GUARD_SHARE * self.model_peak)
        )
        # A joint an earlier check found keeps its estimate where this one is less sure.
        extra = np.where(sure, extra, self.extra)
        sure |= self.extra > 0
        # The learning error e1' + K1 e1 stays in phase with the learned torque while
        # K1 <= K2 / I (the module notes of rbfnn.defaults): broken where I is past it.
        inertia = self.model_peak + extra
        # Broken by the rotor: gains that kept the rule on the model (a user's gains that
        # break it on the model itself, the paper's on its arm among them, are the user's).
        kept = ctrl.K2_ >= ctrl.K1_ * self.model_peak
        broken = sure & kept & (ctrl.K2_ < ctrl.K1_ * inertia)
        if not broken.any():
            return None
        traj, dt = ctrl.trajectory_, self.dt
        from rbfnn.robots import with_armature

        model = with_armature(robot, extra)
        if _is_auto(ctrl.K1) and _is_auto(ctrl.K2):
            K1, K2 = default_gains(model, traj, dt, lag=ctrl.lag_)
        else:  # the user's gains stay; the learning corner keeps the phase (K1 <= K2 / I)
            K1 = ctrl.K1_
            K2 = ctrl.K2_
        K1, K2 = np.array(K1, dtype=float), np.array(K2, dtype=float)
        corner = np.where(broken, np.minimum(K1, 0.5 * K2 / inertia), K1)
        floor = np.minimum(learning_corner_floor(model, traj, K2), corner)
        plan = ctrl.plan_retune(K1, K2, model)
        return broken, armature, extra, model, K1, K2, corner, inertia, floor, plan

    def _act(self, i: int, t: float, mate: float, runaway: bool = False) -> GuardEvent:
        ctrl = self.ctrl
        state = self._best_state[i]
        if state is not None:
            ctrl.restore_learning(state, [i])
        lam = ctrl.lam_
        if not lam_at_floor(lam[i], self.floor[i]):
            # A rise means the joint's true inertia is past what the corner allows, by an
            # unknown factor: the corner goes to the floor of the guarantee's whole range at
            # once, as each rise costs periods of error.
            lam[i] = self.floor[i]
            action = "corner"
        elif self._rate_steps[i] < GUARD_RATE_STEPS:
            # Past the range the floor is made for: a lower corner and a slower rate.
            lam[i] /= GUARD_STEP
            ctrl.learn_scale_[i] /= GUARD_STEP
            self._rate_steps[i] += 1
            action = "rate"
        else:
            # The last resort: the joint keeps what its best period started from, and learns
            # no more.
            ctrl.learn_scale_[i] = 0.0
            self._stopped[i] = True
            action = "stop"
        ctrl.guarded_ = True
        # The period in which it acted holds the transient back to the restored learning.
        self._hold[i] = 2
        event = GuardEvent(
            t=float(t),
            joint=self.names[i],
            index=i,
            action=action,
            mate=float(mate),
            best=float(self._best[i]),
            period=self._period,
            corner=float(lam[i]),
            scale=float(ctrl.learn_scale_[i]),
            runaway=runaway,
        )
        self.events_.append(event)
        return event

    def summary(self) -> dict[str, Any]:
        """JSON-able: the rule's constants and every event (``Result.meta["guard"]``)."""
        return {
            "rise": GUARD_RISE,
            "runaway": GUARD_RUNAWAY,
            "range": GUARD_RANGE,
            "step": GUARD_STEP,
            "events": [ev.to_dict() for ev in self.events_],
        }


def lam_at_floor(lam: float, floor: float) -> bool:
    """Whether a learning corner is at (or below) the guard's floor."""
    return lam <= floor * (1.0 + 1e-9)


def make_guard(
    ctrl: Any,
    trajectory: Any,
    dt: float,
    estimator: Estimator | None = None,
    *,
    end: float = np.inf,
    unlocked: Callable[[], AbstractContextManager] = nullcontext,
) -> LearningGuard | None:
    """The guard of a set-up controller, or None where it has none: a controller that does not
    learn, or one whose ``guard`` parameter is False.

    Parameters
    ----------
    ctrl : Controller
    trajectory : PeriodicTrajectory
        Its reference: the guard's period is its period (for one that never repeats, its
        metrics window).
    dt : float
        Control period, s.
    estimator : callable, optional
        ``estimator(k0, k1) -> (armature, std, excited)`` (nv,) each: the joints' rotor inertia
        from what the run measured and commanded over ticks ``[k0, k1)`` (the engine's, by
        :func:`rbfnn.identification.fit`); None: the guard does not check the loop's response.
    end : float
        The run's tick count (no check is made at its end).
    unlocked : callable
        A context in which the check of the loop's response fits and plans its retune, which
        changes nothing of the controller (:class:`LearningGuard`).
    """
    if not getattr(ctrl, "learns", False) or not getattr(ctrl, "guard", True):
        return None
    robot = ctrl.robot_
    span = trajectory.period if trajectory.repeats else trajectory.window
    floor = learning_corner_floor(robot, trajectory, ctrl.K2_)
    floor = np.minimum(floor, ctrl.lam_)
    names = [robot.velocity_joint(i) for i in range(robot.nv)]
    peak = peak_inertia(robot, trajectory)
    return LearningGuard(ctrl, span / dt, dt, floor, names, peak=peak, estimator=estimator,
                         end=end, unlocked=unlocked)  # fmt: skip
