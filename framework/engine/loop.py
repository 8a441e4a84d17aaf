"""The simulation loop: a sampled controller on a continuous plant, for one run or a batch.

The controller runs every ``control_dt`` and its torque is held (zero-order hold) while the
plant, Pinocchio's ABA or MuJoCo, is integrated over ``substeps`` steps of the hold interval
(the plant backend's ``hold``: ``advance(q, v, tau) -> (q, v)``). What depends
on the reference alone (desired states, the controllers' features) is computed ahead in
vectorised chunks, so the per-tick loop holds only small array operations and the plant's
dynamics calls.

One loop serves both forms. What differs is the plant's step (:class:`~.plant.PlantStep`:
``pin.aba`` or ``pin.abaInParallel``; MuJoCo's: one ``MjData`` per run) and the controller's
kernel (:mod:`.kernels`: one run's controller or a batch's); the arrays are (n,) for one run
and (B, n) for a batch. Checks, integrators, recording, snapshots, callbacks, progress, Ctrl-C
and divergence are written once.
"""

from __future__ import annotations

import time
import warnings
from contextlib import suppress
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers.guard import LearningGuard, make_guard
from ..errors import SimulationDiverged, SimulationInterrupted
from ..parallel import one_blas_thread
from ..progress import progress_sink
from ..result import Result
from ..sampled_loop import LoopLag
from .actuation import ActuatorBank
from .checks import RunSetup, initial_state
from .kernels import OneRun, batch_kernel, chunk_for
from .plant import plant_step, torque_limits
from .profiles import loop_lag
from .recording import Recorder, Snapshots, divergence_message, saturation_log
from .sensing import SensorBank

__all__ = ["execute", "run_lag", "run_meta"]


def run_lag(run: RunSetup, b: int) -> LoopLag | None:
    """:func:`~.profiles.loop_lag` of run ``b``'s sensing and actuation."""
    return loop_lag(
        None if run.sensing is None else run.sensing[b],
        None if run.actuation is None else run.actuation[b],
    )


@one_blas_thread
def execute(run: RunSetup) -> list[Result]:
    """Run a checked setup to its end; one :class:`Result` per run, in order.

    Raises
    ------
    SimulationInterrupted
        Ctrl-C once the tick loop has started; ``.result`` holds the ticks done so far (one
        Result for a single run, the list for a batch).
    SimulationDiverged
        A run diverged and ``run.on_divergence == "raise"``; ``.result`` as above.
    """
    robot, B, batched, dt, n_ticks = run.robot, run.B, run.batched, run.control_dt, run.n_ticks
    nq, nv = robot.nq, robot.nv
    if run.setup:
        for b, (c, tr) in enumerate(zip(run.ctrls, run.trajectories, strict=True)):
            c.setup(robot, tr, dt, lag=run_lag(run, b), friction=run.plants[b].dry_friction)
    lims = [torque_limits(p.robot, run.torque_limit, run.owner) for p in run.plants]
    lim = None if lims[0] is None else (np.array(lims) if batched else lims[0])
    nlim = None if lim is None else -lim
    q, v = _start(run)

    # The real loop's links, None where every run's is ideal.
    sense = None if run.sensing is None else SensorBank(run.sensing, robot, dt, q, v, batched)
    act = None
    if run.actuation is not None and any(a.shapes_torque for a in run.actuation):
        act = ActuatorBank(run.actuation, robot, dt, lims, batched)
    rec = Recorder(
        n_ticks,
        nq,
        nv,
        batch=B if batched else None,
        shared_ref=run.shared_ref,
        measured=sense is not None,
        applied=act is not None,
    )
    Q, V, E, FB, FF = rec.Q, rec.V, rec.E, rec.FB, rec.FF
    QM, VM, TA = rec.QM, rec.VM, rec.TA
    vector_space = nq == nv
    snap = Snapshots(n_ticks, dt, run.record_state_every)
    every_state = snap.every
    plant = plant_step(run.plants, batched, run.threads)
    error, model = plant.error, robot.model
    kernel = batch_kernel(run.ctrls) if batched else OneRun(run.ctrls[0])
    step, check, states = kernel.step, kernel.check, kernel.states
    # A supervised controller's guard watches the controller inside (the supervisor is the
    # outer layer, for what the guard does not catch).
    guards = [
        make_guard(
            getattr(c, "inner", c), tr, dt, _estimator(run, rec, b, sense is not None), end=n_ticks
        )
        for b, (c, tr) in enumerate(zip(run.ctrls, run.trajectories, strict=True))
    ]
    watched = any(g is not None for g in guards)
    guard_at = _next_due(guards)
    advance = plant.hold(run.integrator, dt, run.substeps, q, v)
    callback, cb_every = run.callback, run.callback_every
    bar = progress_sink(run.progress, n_ticks * dt, run.owner)
    live = np.ones(B, dtype=bool)
    done = np.full(B, n_ticks)  # each run's first bad tick, or n_ticks
    bad_joint: list[int | None] = [None] * B

    precompute = 0.0
    wall0 = time.perf_counter()
    base = k = stop = 0
    chunk_ran = False
    interrupted = True  # until the loop ends without a KeyboardInterrupt

    # Ctrl-C is caught around the loop, not per tick: a try block per tick would cost time.
    with np.errstate(all="ignore"), plant.quiet(), suppress(KeyboardInterrupt):
        # divergence is detected per chunk below, not by warnings
        chunk = chunk_for(run.ctrls, run.chunk)
        # A guard's early check of the loop's response ends a chunk, so that it acts there.
        for base, stop in _chunks(n_ticks, chunk, guards):
            chunk_ran = False  # first, so that an interrupt in the precompute counts no tick
            tp = time.perf_counter()
            t, refs, QD, VD = rec.reference(robot, run.trajectories, base, stop, dt)
            rows = kernel.features(t, refs)
            QR, VR = QD, VD  # the reference the controller compares its measurement with
            if sense is not None:
                sense.chunk(stop - base)
                QR, VR = sense.references(QD, VD, base)  # through the same chain
            precompute += time.perf_counter() - tp
            for k in range(base, stop):
                j = k - base
                if sense is None:
                    qs, vs = q, v
                else:  # the controller sees the measurement; the records keep the true state
                    if not vector_space:
                        E[k] = error(model, q, QD[j])
                    qs, vs = sense.measure(q, v, k, j)
                    QM[k] = qs
                    VM[k] = vs
                e = error(model, qs, QR[j])
                if k:
                    fb, ff = step(e, VR[j] - vs, qs, vs, rows[j])
                else:  # the first tick checks what the controller returns
                    fb, ff = check(step(e, VR[j] - vs, qs, vs, rows[j]))
                tau = fb + ff
                if act is not None:
                    tau = act.command(tau, k)  # delay and slew
                if lim is not None:
                    tau = np.minimum(np.maximum(tau, nlim), lim)
                if act is not None:
                    tau = act.envelope(tau, v)
                    TA[k] = tau
                Q[k] = q
                V[k] = v
                if not vector_space and sense is None:
                    E[k] = e
                FB[k] = fb
                FF[k] = ff
                if k % every_state == 0:
                    snap.take(k, states)
                if k == guard_at:  # a period ends: what it learned, for the guard
                    guard_at = _keep_states(guards, kernel, run.ctrls, k, batched)
                if callback is not None and k % cb_every == 0:
                    callback = _call_safely(callback, k * dt, q, np.broadcast_to(QD[j], q.shape))
                q, v = advance(q, v, tau)  # the plant over the hold interval
            chunk_ran = True
            for b, tick, joint in rec.close_chunk(base, stop, run.velocity_bound, q, v, live):
                done[b], bad_joint[b], live[b] = tick, joint, False
            if watched:
                measured = _measured_errors(rec, sense, QR, base, stop, error, model)
                if _guard_chunk(guards, kernel, measured, base, live, batched):
                    # The guard changed a run's learning: a batch steps that run on its own.
                    kernel = batch_kernel(run.ctrls)
                    step, check, states = kernel.step, kernel.check, kernel.states
            if bar is not None:
                bar.update((stop - base) * dt)
            if not live.any():
                break
        interrupted = False
    n_ran = n_ticks
    if interrupted:
        # Ticks before k are complete (k < base: chunk ``base`` had not started), or the whole
        # chunk when the interrupt came after its last tick.
        n_ran = stop if chunk_ran else max(k, base)
        if n_ran > base:  # the part of the chunk done gets the chunk's own checks
            with np.errstate(all="ignore"):
                last = (Q[n_ran - 1], V[n_ran - 1])
                for b, tick, joint in rec.close_chunk(base, n_ran, run.velocity_bound, *last, live):
                    done[b], bad_joint[b], live[b] = tick, joint, False
    if bar is not None:
        bar.close()
    kernel.finish()
    wall = time.perf_counter() - wall0
    interrupt_message = (
        f"The simulation was interrupted at t = {n_ran * dt:.6g} s of {n_ticks * dt:.6g} s."
    )
    ends = _Ends(n_ran, done, bad_joint, interrupted, interrupt_message, wall, precompute)
    results = [_result(run, rec, snap, lims, ends, b, plant) for b in range(B)]
    for res, guard, c in zip(results, guards, run.ctrls, strict=True):
        if guard is not None:
            res.meta["guard"] = guard.summary()
        if hasattr(c, "trips_"):
            res.meta["supervisor"] = c.summary()
    held: Any = results if batched else results[0]
    if interrupted:
        raise SimulationInterrupted(interrupt_message, held)
    diverged = [r for r in results if r.status == "diverged"]
    if diverged and run.on_divergence == "raise":
        raise SimulationDiverged(diverged[0].message, held)
    return results


def _chunks(n: int, chunk: int, guards: list[LearningGuard | None]):
    """``(base, stop)`` of each chunk of ``n`` ticks: ``chunk`` ticks, ended early at a guard's
    next early check or look for a runaway (read as each chunk starts: each schedules the
    next)."""
    base = 0
    while base < n:
        stop = min(n, base + chunk)
        for g in guards:
            if g is None:
                continue
            for at in (g.early, g.look):
                if at is not None and base < at < stop:
                    stop = at
        yield base, stop
        base = stop


def _measured_errors(rec: Recorder, sense, QR, lo: int, hi: int, error, model) -> np.ndarray:
    """The position errors the controllers measured over ticks ``[lo, hi)``: (K, nv) or
    (K, B, nv). Without sensing they are the recorded errors; with it, the measured positions
    against the reference through the same chain, as the tick computed them."""
    if sense is None:
        return rec.E[lo:hi]
    QM = rec.QM[lo:hi]
    if QM.shape[-1] == rec.E.shape[-1]:  # a vector space: q_d - q
        return QR[: hi - lo] - QM
    out = np.empty(QM.shape[:-1] + (rec.E.shape[-1],))
    for j in range(hi - lo):
        out[j] = error(model, QM[j], QR[j])
    return out


def _estimator(run: RunSetup, rec: Recorder, b: int, measured: bool):
    """Run ``b``'s estimate of its joints' rotor inertia for its guard (:mod:`.response`)."""
    if not getattr(run.ctrls[b], "learns", False):
        return None
    from .response import response_estimator

    sensing = None if run.sensing is None else run.sensing[b]
    actuation = None if run.actuation is None else run.actuation[b]
    return response_estimator(
        run.robot,
        rec,
        b if run.batched else None,
        run.control_dt,
        0 if actuation is None else actuation.delay,
        0 if sensing is None else sensing.delay,
        measured,
        _saturation(run, b),
    )


def _saturation(run: RunSetup, b: int) -> np.ndarray | None:
    """Run ``b``'s torque saturation, (nv,) N m or N: ``torque_limit``, or else the peak of its
    motor's torque-speed envelope (the effort limit); None where nothing clips the command."""
    robot = run.plants[b].robot
    lim = torque_limits(robot, run.torque_limit, run.owner)
    if lim is not None:
        return lim
    actuation = None if run.actuation is None else run.actuation[b]
    if actuation is not None and actuation.no_load_speed is not None:
        return np.asarray(robot.effort_limit, dtype=float)
    return None


def _next_due(guards: list[LearningGuard | None]) -> int:
    """The next tick at which a guard wants the learned state (-1: none)."""
    due = [g.due for g in guards if g is not None]
    return min(due) if due else -1


def _keep_states(guards: list[LearningGuard | None], kernel: Any, ctrls, k: int, batched: bool):
    """Give each guard due at tick ``k`` its controller's learned state; the next due tick."""
    if batched:
        kernel.finish()  # a batch's learned state lives in the kernel until then
    for g, c in zip(guards, ctrls, strict=True):
        if g is not None and g.due == k:
            g.keep(c.state())
    return _next_due(guards)


def _guard_chunk(
    guards: list[LearningGuard | None],
    kernel: Any,
    measured: np.ndarray,
    base: int,
    live: np.ndarray,
    batched: bool,
) -> bool:
    """Feed each run's guard its measured errors of the chunk; whether any of them acted."""
    if batched:
        kernel.finish()  # the guards read (and restore) the controllers' own learned state
    acted = False
    for b, guard in enumerate(guards):
        if guard is None or not live[b]:
            continue
        block = measured[:, b] if batched else measured
        acted |= bool(guard.observe(block, base))
    return acted and batched


def _start(run: RunSetup) -> tuple[np.ndarray, np.ndarray]:
    """The initial state: (nq,), (nv,) for one run, (B, nq), (B, nv) for a batch."""
    starts = [
        initial_state(run.robot, tr, q0, v0)
        for tr, q0, v0 in zip(run.trajectories, run.q0, run.v0, strict=True)
    ]
    if not run.batched:
        return starts[0]
    return np.array([s[0] for s in starts]), np.array([s[1] for s in starts])


@dataclass(frozen=True)
class _Ends:
    """How the tick loop ended, for every run of it.

    Attributes
    ----------
    n_ran : int
        Ticks done before the loop stopped (every tick, unless interrupted).
    done : numpy.ndarray of int, shape (B,)
        Each run's first bad tick, or the run's tick count.
    bad_joint : list of int or None
        The joint that diverged first, per run.
    interrupted : bool
        Whether Ctrl-C stopped the loop.
    interrupt_message : str
    wall, precompute : float
        Seconds of the whole loop, and of its precomputed chunks.
    """

    n_ran: int
    done: np.ndarray
    bad_joint: list[int | None]
    interrupted: bool
    interrupt_message: str
    wall: float
    precompute: float


def _result(
    run: RunSetup, rec: Recorder, snap: Snapshots, lims: list, ends: _Ends, b: int, plant: Any
) -> Result:
    """Run ``b``'s :class:`Result`: its status, message, settings, what the plant recorded
    (``plant.meta``: MuJoCo's joint limits) and the ticks it kept."""
    robot, dt, batched = run.robot, run.control_dt, run.batched
    n_done = int(min(ends.done[b], ends.n_ran))
    if ends.done[b] < run.n_ticks:
        status = "diverged"
        message = divergence_message(robot, n_done, dt, ends.bad_joint[b], run.velocity_bound)
    elif ends.interrupted:
        status, message = "interrupted", ends.interrupt_message
    else:
        status, message = "success", ""
    meta = run_meta(run, b, ends.wall)
    meta["precompute_s"] = ends.precompute
    meta.update(plant.meta(b, n_done, dt))
    if batched:
        meta["batch"] = {"size": run.B, "index": b}
    if lims[b] is not None:
        FB, FF = rec.FB, rec.FF
        fb_b, ff_b = (FB[:n_done, b], FF[:n_done, b]) if batched else (FB[:n_done], FF[:n_done])
        meta["saturation"] = saturation_log(fb_b + ff_b, lims[b], dt, robot)
    extras = snap.extras(n_done, b)
    res = rec.result(n_done, status, message, meta, extras, b=b if batched else None)
    # A run of a batch whose own loop is ideal records what its run alone would.
    if run.sensing is not None and run.sensing[b].ideal:
        res.q_meas = res.v_meas = None
    if run.actuation is not None and not run.actuation[b].shapes_torque:
        res.tau_applied = None
    return res


def run_meta(run: RunSetup, b: int, wall: float) -> dict[str, Any]:
    """JSON-able settings of run ``b``, stored in ``Result.meta``."""
    robot, ctrl, trajectory, plant = run.robot, run.ctrls[b], run.trajectories[b], run.plants[b]
    return {
        "robot": robot.name,
        # Enough to load the same arm again (``rbfnn view`` rebuilds it from these).
        "urdf": None if robot.urdf_path is None else str(robot.urdf_path),
        "locked": {k: float(v) for k, v in robot.locked.items()},
        "joint_names": robot.joint_names,
        "nq": robot.nq,
        "nv": robot.nv,
        "controller": ctrl.params(),
        "control_dt": run.control_dt,
        "substeps": run.substeps,
        "integrator": run.integrator,
        "duration": run.n_ticks * run.control_dt,
        "period": trajectory.period,
        "trajectory": repr(trajectory),
        "plant": plant.params(),
        "wall_s": wall,
        **_loop_meta("sensing", run.sensing, b),
        **_loop_meta("actuation", run.actuation, b),
    }


def _loop_meta(name: str, links: list | None, b: int) -> dict[str, Any]:
    """``{name: settings}`` of run ``b``'s sensing or actuation, or nothing where it is ideal."""
    if links is None or links[b].ideal:
        return {}
    return {name: links[b].params()}


def _call_safely(callback, t, q, q_des):
    try:
        callback(t, q, q_des)
        return callback
    except Exception as exc:  # a viewer must never end a run
        warnings.warn(f"The simulation callback failed and was disabled: {exc}", stacklevel=3)
        return None
