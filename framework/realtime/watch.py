"""The learning guard on the wall clock: the same :class:`~rbfnn.controllers.guard.LearningGuard`
as in a simulation, fed from the driver's own records, its work off the tick.

The guard needs, per block of ticks, the position errors the controller measured, and for its
checks of the loop's response the measured positions and commanded torques of up to a period
(:mod:`rbfnn.engine.response`, the fit of ``rbfnn identify --log``). A fit takes tenths of a
second: on the tick it would cost hundreds of misses. So the tick only writes its row into ring
buffers and, at each block's end, hands the block to the guard's thread. That thread runs
:meth:`LearningGuard.observe` holding the controller's lock (the tick takes it around the
controller's step), and releases the lock while a check fits the loop's response and plans
its retune (``unlocked`` of :class:`~rbfnn.controllers.guard.LearningGuard`). The fit itself
runs in a child process (:mod:`.fit_process`): in a thread it would hold the interpreter for
milliseconds at a time. What the tick waits for is the guard's bookkeeping and its changes to
the controller.
"""

from __future__ import annotations

import queue
import threading
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from ..controllers import Controller

__all__ = ["Ring", "GuardWatch"]

#: Seconds of ticks the rings keep beyond a period, for the guard's thread to lag by.
GUARD_LAG = 5.0


class Ring:
    """The last ``capacity`` rows of a per-tick record, indexed by absolute tick.

    ``ring[k0:k1]`` gives rows ``k0 .. k1 - 1`` (all within the last ``capacity`` written) as
    one array (IndexError where some are not); ``ring.write(k, row)`` sets row ``k``.
    """

    def __init__(self, capacity: int, width: int) -> None:
        self.capacity = int(capacity)
        self.data = np.zeros((self.capacity, width))
        self.top = 0  # one past the newest tick written

    def write(self, k: int, rows: np.ndarray) -> None:
        """Row ``k`` (``rows`` of shape (width,)), or rows ``k ..`` (``rows`` (n, width)),
        each tick after the last written."""
        if rows.ndim == 1:
            self.data[k % self.capacity] = rows
            self.top = k + 1
        else:
            self.data[np.arange(k, k + len(rows)) % self.capacity] = rows
            self.top = k + len(rows)

    def holds(self, k0: int, k1: int) -> bool:
        """Whether rows ``k0 .. k1 - 1`` are all within the last ``capacity`` written."""
        return self.top - self.capacity <= k0 and k1 <= self.top

    def __getitem__(self, sel: slice) -> np.ndarray:
        k0, k1 = sel.start or 0, sel.stop
        if not self.holds(k0, k1):
            raise IndexError(f"ticks {k0}..{k1} are not all in the ring (up to {self.top}).")
        return self.data[np.arange(k0, k1) % self.capacity]


class GuardWatch:
    """A learning controller's guard, fed by a driver loop (see the module notes).

    Parameters
    ----------
    robot : Robot
        The controller's model.
    controller : Controller
        Set up; a learning one (``learns``) whose ``guard`` is on, else :attr:`guard` is None.
    trajectory, dt
        Its reference and control period.
    lock : threading.Lock
        Held by the tick around the controller's step.
    block : int
        Ticks per block handed to the guard.
    command_delay, sensor_delay : int
        The loop's, for aligning the fit.
    bridge : int
        The most missed commands in a row the arm bridges with the last one before it brakes
        (:data:`~.arm.MAX_MISSES` on ``rbfnn arm``; the WELCOME's ``max_misses``).
    """

    def __init__(self, robot: Robot, controller: Controller, trajectory: Any, dt: float,
                 lock: threading.Lock, *, block: int, command_delay: int = 1,
                 sensor_delay: int = 0, bridge: int = 20) -> None:  # fmt: skip
        from ..controllers.guard import make_guard

        self.lock, self.block, self.robot = lock, int(block), robot
        span = trajectory.period if trajectory.repeats else trajectory.window
        # A period's window, and room for the guard's thread to lag behind the tick (a fit takes
        # tenths of a second): a check whose window the tick has overwritten is skipped.
        capacity = int(np.ceil(span / dt)) + max(2 * self.block, int(np.ceil(GUARD_LAG / dt)))
        nq, nv = robot.nq, robot.nv
        self.qm, self.fb, self.ff = Ring(capacity, nq), Ring(capacity, nv), Ring(capacity, nv)
        self.err = Ring(capacity, nv)
        self._gaps: list[tuple[int, int]] = []  # [start, stop) of the gaps past ``bridge``
        self.bridge = int(bridge)
        self._last: int | None = None  # the last tick recorded
        self._handed = 0  # the first tick not yet handed to the guard
        fit_args = (dt, command_delay, sensor_delay)
        self._fit = None

        def estimator(k0: int, k1: int):
            # Called outside the lock (``unlocked``): the rows of [k0, k1) are past, and the
            # tick writes them again only once it has run a ring ahead, which the second look
            # at the ring's top catches.
            braked = any(a < k1 and k0 < b for a, b in self._gaps)
            if braked or not self.qm.holds(k0, k1):
                return None  # the tick ran past the window, or the arm braked within it
            window = (self.qm[k0:k1], self.fb[k0:k1], self.ff[k0:k1])
            if not self.qm.holds(k0, k1):
                return None
            return self._fit.fit(robot, k0, k1, *window, *fit_args)

        @contextmanager
        def unlocked():
            self.lock.release()
            try:
                yield
            finally:
                self.lock.acquire()

        inner = getattr(controller, "inner", controller)
        self.guard = make_guard(inner, trajectory, dt, estimator, unlocked=unlocked)
        self.controller = inner
        self._queue: queue.Queue = queue.Queue()
        self._thread = None
        if self.guard is not None:
            # The fit runs in a process of its own (:mod:`.fit_process`).
            from .fit_process import FitProcess

            self._fit = FitProcess()
            self._thread = threading.Thread(target=self._run, name="rbfnn-guard", daemon=True)
            self._thread.start()

    def record(self, k: int, q: np.ndarray, e: np.ndarray, fb: np.ndarray, ff: np.ndarray,
               ) -> None:  # fmt: skip
        """The tick's row: measured ``q`` (nq,), measured error ``e`` and the command's parts
        (nv,); hands each finished block to the guard's thread. Called with the lock held.

        Ticks the loop skipped since the last row (states read through, see
        :meth:`~.control.ArmLink.receive`) are filled in: the position and error by a straight
        line, the command as the last one (what an arm applies on a missed command). A gap
        longer than ``bridge`` ticks (the arm braked or faulted meanwhile) is filled the same
        for the error blocks, and no check of the loop's response is made across it.
        """
        if self.guard is None:
            return
        last = self._last
        if last is not None and k <= last:
            return  # a tick already recorded
        gap = k - (-1 if last is None else last) - 1
        if gap > 0:
            if last is None:  # the first row recorded is late: the ticks before hold it
                last = -1
                q0, e0, fb0, ff0 = q, e, fb, ff
            else:
                q0, e0 = self.qm[last : last + 1][0], self.err[last : last + 1][0]
                fb0, ff0 = self.fb[last : last + 1][0], self.ff[last : last + 1][0]
            s = np.arange(1, gap + 1)[:, None] / (gap + 1)
            self.qm.write(last + 1, q0 + s * (q - q0))
            self.err.write(last + 1, e0 + s * (e - e0))
            self.fb.write(last + 1, np.tile(fb0, (gap, 1)))
            self.ff.write(last + 1, np.tile(ff0, (gap, 1)))
            if gap > self.bridge:
                self._gaps.append((last + 1, k))
        self.qm.write(k, q)
        self.err.write(k, e)
        self.fb.write(k, fb)
        self.ff.write(k, ff)
        self._last = k
        if k >= self.guard.due:  # a period starts: what it learned, for the guard
            self.guard.keep(self.controller.state())
        while self._handed + self.block <= k + 1:
            k0 = self._handed
            self._handed += self.block
            self._queue.put((k0, self.err[k0 : self._handed].copy()))

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            try:
                if item is None:
                    return
                k0, block = item
                with self.lock:
                    self.guard.observe(block, k0)
            finally:
                self._queue.task_done()

    def drain(self) -> None:
        """Wait until the guard's thread has taken every block handed to it: a loop on a
        simulated clock calls it after each block to act where a simulation acts. Called
        without the lock."""
        if self._thread is not None:
            self._queue.join()

    def close(self) -> None:
        """Let the guard's thread finish what is queued, then stop it and the fit's process."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join(timeout=30.0)
        if self._fit is not None:
            self._fit.close()

    def summary(self) -> dict[str, Any] | None:
        """The guard's summary (``Result.meta["guard"]``), or None without a guard."""
        return None if self.guard is None else self.guard.summary()
