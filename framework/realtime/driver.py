"""A controller for a user's own driver loop: ``update(t, q, v) -> tau``, with no I/O.

A libfranka torque callback, UR RTDE's servo loop and a ros2_control controller's ``update``
each hand the controller one measured state per tick and want one command back within the
period. :class:`Driver` is that call for any rbfnn controller: it holds the controller, the
reference's clock (``t``, s since the start) and the features of the ticks ahead, which a
worker thread computes a chunk at a time before they are needed, so that the tick's own work is
the controller's law alone. A learning controller's guard (:mod:`rbfnn.controllers.guard`)
watches the errors it measures, on a thread of its own (:class:`~.watch.GuardWatch`).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from .arm import HELPER_PRIORITY, MAX_MISSES, realtime_scheduling

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

    from ..controllers import Controller
    from ..sampled_loop import LoopLag

__all__ = ["Driver", "DRIVER_CHUNK"]

#: Ticks of features a chunk holds (its precompute, about 2 ms on UR5 with RBFNN-O, runs on the
#: worker thread while the previous chunk is used).
DRIVER_CHUNK = 1000
#: The interpreter's thread switch interval while a driver runs, as a share of its tick.
SWITCH_SHARE = 0.05


class _Chunk:
    """The reference and features of ticks ``[base, base + n)``."""

    __slots__ = ("ad", "base", "feat", "qd", "vd")

    def __init__(self, base, qd, vd, ad, feat):
        self.base, self.qd, self.vd, self.ad, self.feat = base, qd, vd, ad, feat


class Driver:
    """One controller on a reference, stepped once per tick of a loop that is not rbfnn's.

    Parameters
    ----------
    robot : Robot
        The controller's model of the arm.
    controller : Controller
        Not yet set up (it is, here, for ``robot``, ``trajectory``, ``dt`` and ``lag``).
    trajectory : PeriodicTrajectory
    dt : float
        The loop's control period, s: ``t`` is expected on its ticks.
    lag : rbfnn.sampled_loop.LoopLag, optional
        The loop's delays and velocity estimate, for the default gains.
    chunk : int
        Ticks per precomputed chunk.
    checkpoint : pathlib.Path, optional
        A folder for a checkpoint at every period (:class:`~.checkpoint.CheckpointWriter`,
        written on its own thread).
    resume : Checkpoint, optional
        Start from it: its learned state, and the reference at its phase (``t = 0`` is the
        reference's ``tick * dt``).
    guard_block : float
        Seconds of ticks handed to the learning guard at a time (it then acts within that much
        and its fit's time of a period's end).
    max_misses : int
        The most missed commands in a row the arm bridges before it brakes (the guard fits
        the loop's response across no longer gap).
    run_in : RunIn, optional
        A run-in (:mod:`.run_in`) onto the reference before ``t = run_in.duration``: its
        ticks take the controller's feedback with its learning frozen and the model's
        feedforward, and count in no period. The reference proper starts after it, at its
        phase.

    Attributes
    ----------
    late_chunks : int
        Ticks whose chunk the worker had not finished in time (computed on the tick then).
    offset : int
        The reference's tick where it starts (after the run-in).
    run_in_ticks : int
        The run-in's ticks (0 without one).
    watch : GuardWatch
        The learning guard's (its ``guard`` is None for a controller that does not learn, or
        whose ``guard`` parameter is False).
    """

    def __init__(
        self,
        robot: Robot,
        controller: Controller,
        trajectory: PeriodicTrajectory,
        dt: float,
        *,
        lag: LoopLag | None = None,
        chunk: int = DRIVER_CHUNK,
        checkpoint: Any = None,
        resume: Any = None,
        guard_block: float = 0.1,
        max_misses: int = MAX_MISSES,
        run_in: Any = None,
    ) -> None:
        if chunk < 1:
            raise ParameterError(f"The 'chunk' parameter of Driver must be >= 1. Got {chunk}.")
        self.robot, self.ctrl, self.trajectory = robot, controller, trajectory
        self.dt, self.chunk = float(dt), int(chunk)
        controller.setup(robot, trajectory, self.dt, lag=lag)
        self.offset = 0
        self.period = 0  # periods completed
        if resume is not None:
            controller.set_state(resume.state)
            self.offset, self.period = int(resume.tick), int(resume.period)
        self.run_in = run_in
        self.run_in_ticks = 0
        self._run_in_feat = None
        if run_in is not None:
            self.run_in_ticks = len(run_in.q)
            self._run_in_feat = controller.features(
                run_in.phase, robot.angles(run_in.q), run_in.v, run_in.a
            )
        span = trajectory.period if trajectory.repeats else trajectory.window
        self.period_ticks = max(1, int(round(span / self.dt)))
        self.writer = None
        if checkpoint is not None:
            from .checkpoint import CheckpointWriter

            self.writer = CheckpointWriter(
                checkpoint, {"controller": controller.params(), "robot": robot.name, "dt": self.dt}
            )
        from .watch import GuardWatch

        # The tick holds this lock around the controller's step; the guard's thread around
        # what it reads of the controller and does to it.
        self._step_lock = threading.Lock()
        self.watch = GuardWatch(
            robot, controller, trajectory, self.dt, self._step_lock,
            block=max(1, int(round(guard_block / self.dt))),
            command_delay=0 if lag is None else lag.command_delay,
            sensor_delay=0 if lag is None else lag.sensor_delay, bridge=max_misses,
        )  # fmt: skip
        self.late_chunks = 0
        self._chunks: dict[int, _Chunk] = {}
        self._lock = threading.Lock()
        self._wanted: set[int] = set()
        self._wake = threading.Condition(self._lock)
        self._closed = False
        # The worker must hand the interpreter back to the tick within a fraction of a tick,
        # not Python's default 5 ms: the interval is lowered while the driver lives.
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, SWITCH_SHARE * self.dt))
        self._worker = threading.Thread(target=self._work, name="rbfnn-features", daemon=True)
        self._worker.start()
        first = self.offset // self.chunk
        self._request(first)
        self._request(first + 1)

    # ----------------------------------------------------------------------- features
    def _compute(self, c: int) -> _Chunk:
        base = c * self.chunk
        t = (base + np.arange(self.chunk)) * self.dt
        qd, vd, ad = self.trajectory.evaluate(t)
        feat = self.ctrl.features(t, qd, vd, ad)
        return _Chunk(base, self.robot.configuration(qd), vd, ad, feat)

    def _request(self, c: int) -> None:
        with self._wake:
            if c not in self._chunks and c not in self._wanted:
                self._wanted.add(c)
                self._wake.notify()

    def _work(self) -> None:
        while True:
            with self._wake:
                while not self._wanted and not self._closed:
                    self._wake.wait()
                if self._closed:
                    return
                c = min(self._wanted)
            made = self._compute(c)
            with self._wake:
                self._chunks[c] = made
                self._wanted.discard(c)
                for old in [k for k in self._chunks if k < c - 1]:
                    del self._chunks[old]

    def _row(self, k: int) -> tuple[_Chunk, int]:
        c = k // self.chunk
        got = self._chunks.get(c)
        if got is None:  # the worker is behind: compute it here (a late chunk)
            self.late_chunks += 1
            got = self._compute(c)
            with self._wake:
                self._chunks[c] = got
                self._wanted.discard(c)
        if (k - got.base) == 0 or c + 1 not in self._chunks:
            self._request(c + 1)
        return got, k - got.base

    # ----------------------------------------------------------------------- the tick
    def update(self, t: float, q: np.ndarray, v: np.ndarray, *, learn: bool = True) -> np.ndarray:
        """The torque for the measured state ``q`` (nq,), ``v`` (nv,) at ``t`` s.

        ``t`` is rounded to the nearest tick of ``dt``. With ``learn=False`` the controller's
        learned state is left as it was (an arm holding before its clock starts).

        Returns
        -------
        numpy.ndarray, shape (nv,)
            N m (N on a prismatic joint).
        """
        fb, ff = self.terms(t, q, v, learn=learn)
        return fb + ff

    def terms(self, t: float, q: np.ndarray, v: np.ndarray, *, learn: bool = True):
        """``(tau_fb, tau_ff, q_d, v_d)`` of :meth:`update`, for a loop that records them."""
        k = int(round(t / self.dt))
        if k < 0:
            raise ParameterError(f"Driver.update needs t >= 0. Got {t!r} instead.")
        if k < self.run_in_ticks:
            return self._run_in_terms(k, q, v)
        k += self.offset - self.run_in_ticks
        t -= self.run_in_ticks * self.dt
        ch, j = self._row(k)
        qd, vd = ch.qd[j], ch.vd[j]
        e = self.robot.difference(q, qd)
        feat = None if ch.feat is None else ch.feat[j]
        if not learn:
            fb, ff = self._frozen_step(e, vd - v, q, v, feat)
        elif self.watch.guard is None:
            fb, ff = self.ctrl.step(e, vd - v, q, v, feat)
        else:
            with self._step_lock:
                fb, ff = self.ctrl.step(e, vd - v, q, v, feat)
                if getattr(self.ctrl, "tripped_", None) is None:  # the supervisor's safe law
                    self.watch.record(k - self.offset, q, e, fb, ff)
        if learn and (k + 1) % self.period_ticks == 0:  # a period ends with this tick
            self.period += 1
            if self.writer is not None:
                good = getattr(self.ctrl, "tripped_", None) is None
                self.writer.submit(self.period, k + 1, t + self.dt, good, self.ctrl.state())
        self.last_ = (qd, vd)
        return fb, ff

    def _run_in_terms(self, k: int, q: np.ndarray, v: np.ndarray):
        """The run-in's tick ``k``: the controller's feedback with its learning frozen, and
        the model's feedforward of the run-in's reference."""
        ri = self.run_in
        qd, vd = ri.q[k], ri.v[k]
        e = self.robot.difference(q, qd)
        feat = None if self._run_in_feat is None else self._run_in_feat[k]
        fb, _ = self._frozen_step(e, vd - v, q, v, feat)
        self.last_ = (qd, vd)
        return fb, ri.ff[k].copy()

    def _frozen_step(self, e, de, q, v, feat):
        """The controller's step with its learned state left as it was."""
        state = self.ctrl.state()
        out = self.ctrl.step(e, de, q, v, feat)
        self.ctrl.set_state(state)
        return out

    def helpers(self) -> list[threading.Thread]:
        """The driver's short-working threads besides the caller's: the features' worker and
        the checkpoint writer's (where it has one). A loop under ``SCHED_FIFO`` gives them a
        real-time priority below its own tick's (:func:`~.arm.realtime_scheduling` with their
        ``native_id``): an ordinary process that preempts them while they hold the interpreter
        holds the tick up too. The guard's thread is not among them: a retune's planning
        works for tens of milliseconds on end (40 ms on UR5 with the link's tick of lag),
        which at a real-time priority would keep every ordinary task off its core as long."""
        out = [self._worker]
        if self.writer is not None:
            out.append(self.writer._thread)
        return out

    def schedule_helpers(self, priority: int = HELPER_PRIORITY) -> None:
        """Ask for ``SCHED_FIFO`` at ``priority`` for each of :meth:`helpers` (a loop whose
        own tick the OS granted it calls this)."""
        for th in self.helpers():
            realtime_scheduling(priority=priority, tid=th.native_id)

    def close(self) -> None:
        """Stop the worker thread, the guard's and the checkpoint writer's after what they have
        queued."""
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._worker.join(timeout=1.0)
        self.watch.close()
        sys.setswitchinterval(self._switch)
        if self.writer is not None:
            self.writer.close()

    def __enter__(self) -> Driver:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def time_update(driver: Driver, q: np.ndarray, v: np.ndarray, ticks: int) -> np.ndarray:
    """The wall time of ``ticks`` calls of ``driver.update`` at consecutive ticks, s (ticks,)."""
    out = np.empty(ticks)
    for k in range(ticks):
        t0 = time.perf_counter()
        driver.update(k * driver.dt, q, v)
        out[k] = time.perf_counter() - t0
    return out
