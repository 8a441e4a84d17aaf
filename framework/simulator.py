"""The digital-control simulator: a sampled controller on a continuous plant.

The controller runs every ``control_dt`` and its torque is held (zero-order hold) while the plant,
Pinocchio's ABA, is integrated over ``substeps`` steps of the hold interval by RK4 (default) or
semi-implicit Euler. The adaptation law is integrated at the control rate inside the controller.

Everything that depends on the reference alone (desired states, the controller's
:meth:`~rbfnn.controllers.Controller.features`) is computed ahead in vectorised chunks, so the
per-tick loop holds only small array operations and the plant's ABA calls.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable
from contextlib import suppress
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .controllers import Controller, make_controller
from .controllers.base import check_step_output
from .errors import ParameterError, SimulationDiverged, SimulationInterrupted
from .parallel import one_blas_thread
from .result import Result
from .validation import check_choice, check_int, check_positive_scalar

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["simulate", "INTEGRATORS", "Plant", "SimulationInterrupted"]

INTEGRATORS = ("rk4", "euler")

#: Bytes the precomputed features of one chunk of ticks may take.
FEATURE_BUDGET = 256 * 2**20


def chunk_for(ctrls: Controller | list[Controller], chunk: int) -> int:
    """Ticks per chunk: ``chunk``, or fewer if the controllers' features need it."""
    ctrls = ctrls if isinstance(ctrls, list) else [ctrls]
    per_tick = sum(getattr(c, "feature_bytes", 0) or 0 for c in ctrls)
    return max(1, min(int(chunk), FEATURE_BUDGET // per_tick)) if per_tick else int(chunk)


class Plant:
    """The simulated arm: a robot plus what its URDF does not know.

    Parameters
    ----------
    robot : Robot
        Rigid-body model integrated by ABA (e.g. with a payload added, see
        :func:`rbfnn.robots.with_payload`).
    viscous : float or array_like, shape (nv,)
        Viscous joint friction, N m s/rad: ``tau_f = -viscous * v``.
    coulomb : float or array_like, shape (nv,)
        Coulomb friction, N m: ``tau_f = -coulomb * tanh(v / coulomb_eps)`` (smoothed so that
        RK4 sees a differentiable right-hand side).
    coulomb_eps : float
        Velocity scale of the smoothing, rad/s.
    """

    def __init__(
        self, robot: Robot, viscous: Any = 0.0, coulomb: Any = 0.0, coulomb_eps: float = 1e-2
    ) -> None:
        from .validation import as_gain

        self.robot = robot
        self.viscous = as_gain(viscous, "viscous", "Plant", robot.nv, allow_zero=True)
        self.coulomb = as_gain(coulomb, "coulomb", "Plant", robot.nv, allow_zero=True)
        self.coulomb_eps = check_positive_scalar(coulomb_eps, "coulomb_eps", "Plant")

    @property
    def has_friction(self) -> bool:
        return bool(self.viscous.any() or self.coulomb.any())

    def params(self) -> dict[str, Any]:
        return {
            "robot": self.robot.name,
            "viscous": self.viscous.tolist(),
            "coulomb": self.coulomb.tolist(),
            "coulomb_eps": self.coulomb_eps,
        }


def _friction(plant: Plant) -> Callable[[np.ndarray], np.ndarray] | None:
    """Joint friction torque ``tau_f(v)`` of the plant, or None when it has none."""
    if not plant.has_friction:
        return None
    visc, coul, eps = plant.viscous, plant.coulomb, plant.coulomb_eps
    return lambda v: friction_torque(visc, coul, eps, v)


def friction_torque(viscous, coulomb, eps, v: np.ndarray) -> np.ndarray:
    """Joint friction ``-viscous v - coulomb tanh(v / eps)``, N m, for velocities (..., nv)."""
    return -viscous * v - coulomb * np.tanh(v / eps)


@one_blas_thread
def simulate(
    robot: Robot,
    controller: Controller | str,
    trajectory: PeriodicTrajectory,
    duration: float,
    *,
    control_dt: float = 1e-3,
    substeps: int = 1,
    integrator: str = "rk4",
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    plant: Plant | None = None,
    velocity_bound: float = 1e3,
    record_state_every: float | None = None,
    callback: Callable[[float, np.ndarray, np.ndarray], Any] | None = None,
    callback_every: int = 10,
    progress: bool | str | Callable[[float], Any] = False,
    on_divergence: str = "raise",
    torque_limit: bool | np.ndarray = False,
    setup: bool = True,
    chunk: int = 4096,
) -> Result:
    """Simulate a sampled controller tracking a periodic reference on an arm.

    Parameters
    ----------
    robot : Robot
        The arm. Controllers use it as their model unless given their own nominal model.
    controller : Controller or str
        A controller, or a registry name such as ``"rbfnn-o"``.
    trajectory : PeriodicTrajectory
        The reference, one coordinate per velocity DOF.
    duration : float
        Simulated time, s. The run has ``round(duration / control_dt)`` ticks.
    control_dt : float
        Control period (zero-order hold), s.
    substeps : int
        Plant integration steps per control period.
    integrator : {"rk4", "euler"}
        Classical RK4, or semi-implicit (symplectic) Euler.
    q0, v0 : numpy.ndarray, shapes (nq,), (nv,), optional
        Initial state. Default: the reference at ``t = 0``.
    plant : Plant, optional
        The simulated arm when it differs from ``robot`` (friction, payload). Default: ``robot``.
    velocity_bound : float
        A joint speed above this (rad/s), or a NaN/Inf, ends the run as diverged.
    record_state_every : float, optional
        Seconds between snapshots of the controller's learned state (e.g. RBFNN weights) in
        ``result.extras``. Default: 1000 snapshots over the run.
    callback : callable, optional
        ``callback(t, q, q_des)`` every ``callback_every`` ticks (e.g. a live viewer). If it
        raises, it is disabled with a warning and the run goes on.
    progress : bool, str or callable
        Show a tqdm progress bar (a string is used as its label), or call ``progress(s)`` with
        the simulated seconds completed since the last call.
    on_divergence : {"raise", "return"}
        Raise :class:`~rbfnn.errors.SimulationDiverged` (holding the partial result in
        ``.result``), or return the partial result with ``status == "diverged"``.
        A KeyboardInterrupt (Ctrl-C) once the tick loop has started raises
        :class:`SimulationInterrupted`, which holds the ticks done so far in ``.result``
        (``status == "interrupted"``); during the controller's setup it stays a plain one.
    torque_limit : bool or array_like of shape (nv,)
        Saturate the applied torque: True at the plant URDF's effort limits, or at the given
        limits (N m). The recorded ``tau_fb``/``tau_ff`` are the controller's commands; how
        often each joint saturated is in ``result.meta["saturation"]`` and logged.
    setup : bool
        Call ``controller.setup(robot, trajectory, control_dt)`` first (resetting it). Pass
        False to continue from a controller's current state.
    chunk : int
        Ticks per precomputed block of reference and features (fewer when the controller's
        features would not fit in :data:`FEATURE_BUDGET` bytes, e.g. a large lattice).

    Returns
    -------
    Result

    Notes
    -----
    Called from the main thread, the run holds BLAS to one thread (see
    :func:`rbfnn.parallel.one_blas_thread`): spinning BLAS threads would slow its loop.
    """
    check_positive_scalar(duration, "duration", "simulate")
    dt = check_positive_scalar(control_dt, "control_dt", "simulate")
    substeps = check_int(substeps, "substeps", "simulate")
    check_choice(integrator, "integrator", "simulate", INTEGRATORS)
    check_choice(on_divergence, "on_divergence", "simulate", ("raise", "return"))
    vbound = check_positive_scalar(velocity_bound, "velocity_bound", "simulate")
    n_ticks = int(round(duration / dt))
    if n_ticks < 1:
        raise ParameterError(
            f"The 'duration' parameter of simulate ({duration} s) is shorter than one control "
            f"period ({dt} s)."
        )
    ctrl = make_controller(controller)
    if setup:
        ctrl.setup(robot, trajectory, dt)
    plant = plant if plant is not None else Plant(robot)
    if (plant.robot.nq, plant.robot.nv) != (robot.nq, robot.nv):
        raise ParameterError(
            f"The plant has nq={plant.robot.nq}, nv={plant.robot.nv} but the robot has "
            f"nq={robot.nq}, nv={robot.nv}; expected the same arm."
        )
    nq, nv = robot.nq, robot.nv
    lim = torque_limits(plant.robot, torque_limit)
    nlim = None if lim is None else -lim
    q, v = initial_state(robot, trajectory, q0, v0)
    rec = Recorder(n_ticks, nq, nv)
    Q, V, E, FB, FF = rec.Q, rec.V, rec.E, rec.FB, rec.FF
    vector_space = nq == nv
    snap = Snapshots(n_ticks, dt, record_state_every)

    fric = _friction(plant)
    model, data = plant.robot.model, plant.robot.data
    aba, integ, diff = pin.aba, pin.integrate, pin.difference
    step = ctrl.step
    # Step sizes as arrays: array * array is cheaper than float * array in NumPy.
    h = np.full(nv, dt / substeps)
    h2, h6 = 0.5 * h, h / 6.0
    rk4 = integrator == "rk4"
    bar = progress_bar(progress, n_ticks * dt)
    status, message, n_done = "success", "", n_ticks
    cb_every = max(1, int(callback_every))
    every_state = snap.every

    def states() -> list[dict[str, np.ndarray]]:  # what a snapshot takes (made once)
        return [ctrl.state()]

    precompute = 0.0
    wall0 = time.perf_counter()
    base = k = 0
    interrupted = True  # until the loop ends without a KeyboardInterrupt

    # Ctrl-C is caught around the loop, not per tick, so the loop costs what it did.
    with np.errstate(all="ignore"), suppress(KeyboardInterrupt):
        # divergence is detected below, not by warnings
        chunk = chunk_for(ctrl, chunk)
        for base in range(0, n_ticks, chunk):
            stop = min(n_ticks, base + chunk)
            tp = time.perf_counter()
            t, qd_ang, vd_c, ad_c, qd_c = rec.reference(robot, trajectory, base, stop, dt)
            F = ctrl.features(t, qd_ang, vd_c, ad_c)
            rows = [None] * (stop - base) if F is None else F  # each tick's features
            precompute += time.perf_counter() - tp
            for k in range(base, stop):
                j = k - base
                e = diff(model, q, qd_c[j])
                if k:
                    fb, ff = step(e, vd_c[j] - v, q, v, rows[j])
                else:  # the first tick checks what the controller returns
                    fb, ff = check_step_output(ctrl, step(e, vd_c[j] - v, q, v, rows[j]), nv)
                tau = fb + ff
                if lim is not None:
                    tau = np.minimum(np.maximum(tau, nlim), lim)
                Q[k] = q
                V[k] = v
                if not vector_space:
                    E[k] = e
                FB[k] = fb
                FF[k] = ff
                if k % every_state == 0:
                    snap.take(k, states)
                if callback is not None and k % cb_every == 0:
                    callback = _call_safely(callback, k * dt, q, qd_c[j])
                for _ in range(substeps):
                    # The plant sees the held torque plus its own friction at each stage.
                    if rk4:
                        a1 = aba(model, data, q, v, tau if fric is None else tau + fric(v))
                        v2 = v + h2 * a1
                        q2 = integ(model, q, h2 * v)
                        a2 = aba(model, data, q2, v2, tau if fric is None else tau + fric(v2))
                        v3 = v + h2 * a2
                        q3 = integ(model, q, h2 * v2)
                        a3 = aba(model, data, q3, v3, tau if fric is None else tau + fric(v3))
                        v4 = v + h * a3
                        q4 = integ(model, q, h * v3)
                        a4 = aba(model, data, q4, v4, tau if fric is None else tau + fric(v4))
                        s23 = v2 + v3
                        q = integ(model, q, h6 * (v + v4 + s23 + s23))
                        s23 = a2 + a3
                        v = v + h6 * (a1 + a4 + s23 + s23)
                    else:
                        v = v + h * aba(model, data, q, v, tau if fric is None else tau + fric(v))
                        q = integ(model, q, h * v)
            bad = rec.close_chunk(base, stop, vbound, q, v)
            if bad is not None:
                n_done, joint = bad
                status, message = "diverged", divergence_message(robot, n_done, dt, joint, vbound)
                break
            if bar is not None:
                bar.update((stop - base) * dt)
        interrupted = False
    if interrupted:
        # Ticks before k are complete (k < base: chunk ``base`` had not started).
        n_done = max(k, base)
        interrupt_message = (
            f"The simulation was interrupted at t = {n_done * dt:.6g} s of {n_ticks * dt:.6g} s."
        )
        status, message = "interrupted", interrupt_message
        if n_done > base:  # the part of the chunk done gets the chunk's own checks
            with np.errstate(all="ignore"):
                bad = rec.close_chunk(base, n_done, vbound, Q[n_done - 1], V[n_done - 1])
            if bad is not None:
                n_done, joint = bad
                status, message = "diverged", divergence_message(robot, n_done, dt, joint, vbound)
    if bar is not None:
        bar.close()
    meta = run_meta(
        robot,
        ctrl,
        trajectory,
        plant,
        dt,
        substeps,
        integrator,
        n_ticks,
        time.perf_counter() - wall0,
    )
    meta["precompute_s"] = precompute
    if lim is not None:
        meta["saturation"] = saturation_log(FB[:n_done] + FF[:n_done], lim, dt, robot)
    res = rec.result(n_done, status, message, meta, snap.extras(n_done))
    if interrupted:
        raise SimulationInterrupted(interrupt_message, res)
    if status != "success" and on_divergence == "raise":
        raise SimulationDiverged(message, res)
    return res


def torque_limits(robot: Robot, torque_limit: Any) -> np.ndarray | None:
    """The saturation limits of ``simulate(torque_limit=...)``: (nv,) N m, or None."""
    if torque_limit is False or torque_limit is None:
        return None
    if torque_limit is True:
        return robot.effort_limit
    from .validation import as_gain

    return as_gain(torque_limit, "torque_limit", "simulate", robot.nv)


def saturation_log(tau: np.ndarray, lim: np.ndarray, dt: float, robot: Robot) -> dict[str, Any]:
    """How often the commanded torques (N, nv) exceeded ``lim``; logged when they did."""
    over = np.abs(tau) > lim
    ticks = over.sum(axis=0)
    first = np.flatnonzero(over.any(axis=1))
    out = {
        "limit": [float(x) if np.isfinite(x) else None for x in lim],
        "ticks": ticks.tolist(),
        "fraction": (ticks / max(1, len(tau))).tolist(),
        "first_t": float(first[0] * dt) if first.size else None,
    }
    if first.size:
        worst = int(np.argmax(ticks))
        logging.getLogger("rbfnn").warning(
            "torque saturated on %d of %d joints (most: %s, %.1f %% of ticks; first at t = %.3f s)",
            int((ticks > 0).sum()),
            len(ticks),
            robot.velocity_joint(worst),
            100 * out["fraction"][worst],
            out["first_t"],
        )
    return out


def initial_state(
    robot: Robot, trajectory: PeriodicTrajectory, q0: Any, v0: Any
) -> tuple[np.ndarray, np.ndarray]:
    """The given initial state, or the reference at ``t = 0``: shapes (nq,), (nv,)."""
    qd0, vd0, _ = trajectory.evaluate(np.zeros(1))
    q = robot.configuration(qd0[0]).copy() if q0 is None else _state(q0, robot.nq, "q0")
    v = vd0[0].copy() if v0 is None else _state(v0, robot.nv, "v0")
    return q, v


class Recorder:
    """Preallocated time-major records of one run, or of a batch (``batch`` = B runs).

    Arrays have shape (N, n) for one run and (N, B, n) for a batch. With ``shared_ref`` (all
    runs of the batch track one reference) the reference records ``QD``, ``VD``, ``AD`` are
    stored once, with shape (N, 1, n).
    """

    def __init__(
        self, n_ticks: int, nq: int, nv: int, batch: int | None = None, shared_ref: bool = False
    ) -> None:
        pre = (n_ticks,) if batch is None else (n_ticks, batch)
        ref = (n_ticks, 1) if batch is not None and shared_ref else pre
        self.n_ticks = n_ticks
        self.batch = batch
        self.Q, self.QD = np.empty(pre + (nq,)), np.empty(ref + (nq,))
        self.V, self.E, self.FB, self.FF = (np.empty(pre + (nv,)) for _ in range(4))
        self.VD, self.AD = np.empty(ref + (nv,)), np.empty(ref + (nv,))
        self.vector_space = nq == nv

    def reference(self, robot, trajectory, base, stop, dt):
        """Evaluate and record the reference for ticks ``[base, stop)``."""
        t = np.arange(base, stop) * dt
        qd_ang, vd, ad = trajectory.evaluate(t)
        qd = robot.configuration(qd_ang)
        if self.Q.ndim == 2:
            self.QD[base:stop], self.VD[base:stop], self.AD[base:stop] = qd, vd, ad
        else:
            self.QD[base:stop], self.VD[base:stop], self.AD[base:stop] = (
                qd[:, None],
                vd[:, None],
                ad[:, None],
            )
        return t, qd_ang, vd, ad, qd

    def errors(self, lo: int, hi: int) -> None:
        """Record the errors ``e1 = q_d - q`` of ticks ``[lo, hi)`` from the recorded states,
        for a vector-space configuration (``nq == nv``).

        There ``pin.difference`` is a subtraction, so one over the chunk gives, bit for bit,
        the errors the loop took for the controller, without storing them tick by tick. On a
        manifold the loop stores its own, and this does nothing.
        """
        if self.vector_space:
            np.subtract(self.QD[lo:hi], self.Q[lo:hi], out=self.E[lo:hi])

    def close_chunk(self, lo: int, hi: int, vbound: float, q: np.ndarray, v: np.ndarray):
        """A single run's chunk ``[lo, hi)`` done: its errors, then :meth:`first_bad`."""
        self.errors(lo, hi)
        return self.first_bad(lo, hi, vbound, q, v)

    def bad_runs(self, lo: int, hi: int, vbound: float, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """Which runs of a batch have a bad tick in ``[lo, hi]`` (as :meth:`first_bad` checks;
        ``Q``, ``V`` (B, n): the states after the block): bool (B,), in one pass over the block
        for all runs."""
        sel = slice(lo, hi)
        Vb = self.V[sel]
        ok = (np.abs(Vb) <= vbound).all(axis=(0, 2)) & (np.abs(V) <= vbound).all(axis=1)
        for arr in (self.Q[sel], self.E[sel], self.FB[sel], self.FF[sel]):
            ok &= np.isfinite(arr).all(axis=(0, 2))
        return ~(ok & np.isfinite(Q).all(axis=1))

    def first_bad(self, lo, hi, vbound, q, v, b: int | None = None):
        """First tick in ``[lo, hi]`` (``hi``: the state after the block) that is non-finite or
        over the velocity bound, with the offending velocity index; None if all are fine."""
        sel = (slice(lo, hi),) if b is None else (slice(lo, hi), b)
        Vb = self.V[sel]
        ok = (
            np.isfinite(self.Q[sel]).all(axis=1)
            & np.isfinite(Vb).all(axis=1)
            & np.isfinite(self.E[sel]).all(axis=1)
            & np.isfinite(self.FB[sel]).all(axis=1)
            & np.isfinite(self.FF[sel]).all(axis=1)
            & (np.abs(Vb) <= vbound).all(axis=1)
        )
        if not ok.all():
            k = int(np.argmin(ok))
            row = np.nan_to_num(np.abs(Vb[k]), nan=np.inf)
            cols = np.flatnonzero(
                ~np.isfinite(self.E[sel][k]) | ~np.isfinite(self.FB[sel][k]) | (row > vbound)
            )
            return lo + k, int(cols[0]) if cols.size else None
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.abs(v).max() <= vbound):
            row = np.nan_to_num(np.abs(v), nan=np.inf)
            return hi, int(np.argmax(row))
        return None

    def result(self, n_done, status, message, meta, extras, b: int | None = None) -> Result:
        """The first ``n_done`` ticks as a :class:`Result` (run ``b`` of a batch)."""

        def take(arr: np.ndarray) -> np.ndarray:
            if b is None:
                return np.ascontiguousarray(arr[:n_done])
            if arr.shape[1] < self.batch:
                # A shared reference column: copied, so that the runs' results do not share
                # (and cannot alter each other through) one buffer.
                return arr[:n_done, 0].copy()
            return np.ascontiguousarray(arr[:n_done, b])

        arrays = {
            name: take(getattr(self, attr))
            for name, attr in (
                ("q", "Q"),
                ("v", "V"),
                ("q_des", "QD"),
                ("v_des", "VD"),
                ("a_des", "AD"),
                ("e", "E"),
                ("tau_fb", "FB"),
                ("tau_ff", "FF"),
            )
        }
        dt = meta["control_dt"]
        return Result(
            t=np.arange(n_done) * dt,
            **arrays,
            status=status,
            message=message,
            meta=meta,
            extras=extras,
        )


#: Bytes the snapshots of one run's learned state may take (a 500k-node lattice's weights are
#: 17 MB each, so they are taken less often than a small network's).
SNAPSHOT_BUDGET = 64 * 2**20


class Snapshots:
    """Snapshots of learned state every ``every`` ticks, within a byte budget per run.

    One object serves the B runs of a batch, or a single run (B = 1): :meth:`take` gets their
    states (a list of dicts, in run order) from a callable, and only when some run keeps this
    snapshot. Each run keeps one snapshot in ``stride``, set by the size of its first one so
    that the kept ones take at most :data:`SNAPSHOT_BUDGET` bytes plus one snapshot: a large
    lattice's weights are kept less often than a small network's. A batch keeps for each run
    what its sequential run would, and holds no more.
    """

    def __init__(self, n_ticks: int, dt: float, every_s: float | None) -> None:
        # About 1000 snapshots a run, but never more often than every 10 ms of simulated time
        # (a weight matrix copy per tick would cost as much as the tick).
        self.every = (
            max(1, int(round(every_s / dt)))
            if every_s
            else max(1, n_ticks // 1000, int(round(0.01 / dt)))
        )
        self.dt = dt
        self.n_ticks = n_ticks
        self.kept: list[tuple[int, list]] = []  # (tick, each run's state or None if not kept)
        self._strides: list[int] | None = None  # one per run, from the first snapshot's size

    def take(self, k: int, get: Callable[[], list[dict[str, np.ndarray]]]) -> None:
        """The snapshot of tick ``k`` (a multiple of :attr:`every`): ``get()`` returns the runs'
        states."""
        c = k // self.every  # this snapshot's number
        if self._strides is None:
            states = get()
            calls = max(1, self.n_ticks // self.every)
            sizes = [sum(a.nbytes for a in st.values()) or 1 for st in states]
            self._strides = [max(1, -(-calls * size // SNAPSHOT_BUDGET)) for size in sizes]
        elif all(c % stride for stride in self._strides):
            return  # no run keeps this one: its state is not even copied
        else:
            states = get()
        self.kept.append(
            (k, [st if c % stride == 0 else None for st, stride in zip(states, self._strides)])
        )

    def extras(self, n_done: int, b: int = 0) -> dict[str, np.ndarray]:
        """Run ``b``'s snapshots before tick ``n_done``, as ``Result.extras``."""
        rows = [(k * self.dt, st[b]) for k, st in self.kept if k < n_done and st[b] is not None]
        if not rows:
            return {}
        out = {"t_state": np.array([t for t, _ in rows])}
        for name in rows[0][1]:
            out[name] = np.array([st[name] for _, st in rows])
        return out


def divergence_message(
    robot: Robot, n_done: int, dt: float, joint: int | None, vbound: float
) -> str:
    who = f"joint '{robot.velocity_joint(joint)}'" if joint is not None else "the state"
    return (
        f"The simulation diverged at t = {n_done * dt:.6g} s: {who} became NaN/Inf or exceeded "
        f"the velocity bound of {vbound:g} rad/s (m/s on a prismatic joint). The partial result "
        f"holds the {n_done} ticks "
        "before."
    )


def run_meta(robot, ctrl, trajectory, plant, dt, substeps, integrator, n_ticks, wall) -> dict:
    """JSON-able settings of a run, stored in ``Result.meta``."""
    return {
        "robot": robot.name,
        # Enough to load the same arm again (``rbfnn view`` rebuilds it from these).
        "urdf": None if robot.urdf_path is None else str(robot.urdf_path),
        "locked": {k: float(v) for k, v in robot.locked.items()},
        "joint_names": robot.joint_names,
        "nq": robot.nq,
        "nv": robot.nv,
        "controller": ctrl.params(),
        "control_dt": dt,
        "substeps": substeps,
        "integrator": integrator,
        "duration": n_ticks * dt,
        "period": trajectory.period,
        "trajectory": repr(trajectory),
        "plant": plant.params(),
        "wall_s": wall,
    }


def _state(x: Any, n: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float).copy()
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"The '{name}' parameter of simulate must be a finite array of shape ({n},). Got "
            f"shape {arr.shape} instead."
        )
    return arr


def _call_safely(callback, t, q, q_des):
    try:
        callback(t, q, q_des)
        return callback
    except Exception as exc:  # a viewer must never end a run
        warnings.warn(f"The simulation callback failed and was disabled: {exc}", stacklevel=3)
        return None


def progress_bar(progress: bool | str | Callable[[float], Any], total: float):
    """A progress sink over simulated seconds: a tqdm bar, a user callable, or None.

    ``progress`` may be True (a bar), a string (a bar with that label), or a callable that
    receives the simulated seconds completed since its last call.
    """
    if not progress:
        return None
    if callable(progress):
        return _CallableProgress(progress)
    from .progress import bar

    return bar(total, progress if isinstance(progress, str) else "simulate")


class _CallableProgress:
    def __init__(self, fn: Callable[[float], Any]) -> None:
        self.fn = fn

    def update(self, seconds: float) -> None:
        self.fn(seconds)

    def close(self) -> None:
        pass
