"""Batched simulation: B independent runs stepped in lockstep.

The plants of all runs are integrated together: one ``pin.abaInParallel`` call over a
``pin.ModelPool`` per RK4 stage, and one NumPy operation per arithmetic step on (B, n) arrays,
so the Python overhead of a tick is paid once for the whole batch. Each run keeps its own
controller; the runs may differ in controller type, gains, nodes, widths, seeds and reference.
The arithmetic is the same as :func:`rbfnn.simulate`'s, element by element, so every run of a
batch reproduces its sequential simulation.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .controllers import Controller, make_controller
from .controllers.batched import batch_step
from .errors import ParameterError
from .parallel import one_blas_thread
from .result import Result
from .simulator import (
    INTEGRATORS,
    Plant,
    Recorder,
    Snapshots,
    chunk_for,
    divergence_message,
    friction_torque,
    initial_state,
    progress_bar,
    run_meta,
    saturation_log,
    torque_limits,
)
from .validation import check_choice, check_int, check_positive_scalar

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = ["simulate_batch"]


@one_blas_thread
def simulate_batch(
    robot: Robot,
    controllers: Sequence[Controller | str],
    trajectory: PeriodicTrajectory | Sequence[PeriodicTrajectory],
    duration: float,
    *,
    control_dt: float = 1e-3,
    substeps: int = 1,
    integrator: str = "rk4",
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    plants: Sequence[Plant] | None = None,
    velocity_bound: float = 1e3,
    record_state_every: float | None = None,
    threads: int = 1,
    torque_limit: bool | np.ndarray = False,
    progress: bool | str = False,
    setup: bool = True,
    chunk: int = 4096,
) -> list[Result]:
    """Simulate B runs in lockstep; the batched form of :func:`rbfnn.simulate`.

    Parameters
    ----------
    robot : Robot
        The arm shared by all runs.
    controllers : sequence of Controller or str, length B
        One controller per run (distinct instances).
    trajectory : PeriodicTrajectory or sequence of B
        One reference for all runs, or one per run.
    duration, control_dt, substeps, integrator, velocity_bound, record_state_every, chunk
        As in :func:`rbfnn.simulate`.
    q0, v0 : numpy.ndarray, shape (nq,) / (nv,) or (B, nq) / (B, nv), optional
        Initial states; default each run's reference at ``t = 0``.
    plants : sequence of Plant, length B, optional
        Per-run plants (friction may differ; runs whose plant robot differs from the first are
        integrated by per-run ABA calls). Default: ``robot`` for all.
    torque_limit : bool or array_like of shape (nv,)
        Saturate every run's applied torque, as in :func:`rbfnn.simulate` (at the URDF's
        effort limits of each run's plant when True).
    threads : int
        Threads of ``pin.abaInParallel``.
    progress : bool or str
        tqdm progress bar.
    setup : bool
        Set each controller up first.

    Returns
    -------
    list of Result, length B
        A run that diverges stops being recorded at its first bad tick (``status ==
        "diverged"``, partial arrays); the others go on. Nothing is raised.

    Notes
    -----
    Called from the main thread, the run holds BLAS to one thread (see
    :func:`rbfnn.parallel.one_blas_thread`): spinning BLAS threads would slow its loop.
    """
    check_positive_scalar(duration, "duration", "simulate_batch")
    dt = check_positive_scalar(control_dt, "control_dt", "simulate_batch")
    substeps = check_int(substeps, "substeps", "simulate_batch")
    threads = check_int(threads, "threads", "simulate_batch")
    check_choice(integrator, "integrator", "simulate_batch", INTEGRATORS)
    vbound = check_positive_scalar(velocity_bound, "velocity_bound", "simulate_batch")
    ctrls = [make_controller(c) for c in controllers]
    B = len(ctrls)
    if B == 0:
        raise ParameterError("simulate_batch needs at least one controller.")
    if len({id(c) for c in ctrls}) != B:
        raise ParameterError("simulate_batch needs a distinct controller instance per run.")
    trajs = list(trajectory) if isinstance(trajectory, Sequence) else [trajectory] * B
    if len(trajs) != B:
        raise ParameterError(
            f"simulate_batch got {len(trajs)} trajectories for {B} controllers; expected one or B."
        )
    shared_ref = all(tr is trajs[0] for tr in trajs)
    n_ticks = int(round(duration / dt))
    if n_ticks < 1:
        raise ParameterError(
            f"The 'duration' of simulate_batch ({duration} s) is shorter than one control period."
        )
    plants = list(plants) if plants is not None else [Plant(robot)] * B
    if len(plants) != B:
        raise ParameterError(f"simulate_batch got {len(plants)} plants for {B} controllers.")
    for p in plants:
        if (p.robot.nq, p.robot.nv) != (robot.nq, robot.nv):
            raise ParameterError("Every plant of simulate_batch must be the robot's arm.")
    if setup:
        for c, tr in zip(ctrls, trajs):
            c.setup(robot, tr, dt)
    nq, nv = robot.nq, robot.nv
    lims = [torque_limits(p.robot, torque_limit) for p in plants]
    lim = None if lims[0] is None else np.array(lims)
    nlim = None if lim is None else -lim
    vector_space = nq == nv

    Q = np.empty((B, nq))
    V = np.empty((B, nv))
    q0s = np.broadcast_to(q0, (B, nq)) if q0 is not None else [None] * B
    v0s = np.broadcast_to(v0, (B, nv)) if v0 is not None else [None] * B
    for b in range(B):
        Q[b], V[b] = initial_state(robot, trajs[b], q0s[b], v0s[b])

    rec = Recorder(n_ticks, nq, nv, batch=B, shared_ref=shared_ref)
    snaps = Snapshots(n_ticks, dt, record_state_every)
    every_state = snaps.every
    fd = _BatchDynamics(plants, B, threads)
    model = robot.model
    integ, diff = pin.integrate, pin.difference
    h = np.full((B, nv), dt / substeps)
    h2, h6 = 0.5 * h, h / 6.0
    rk4 = integrator == "rk4"
    E = np.empty((B, nv))
    done = np.full(B, n_ticks)  # first bad tick of each run
    bad_joint: list[int | None] = [None] * B  # and the velocity index that was bad there
    bar = progress_bar(progress, n_ticks * dt)
    precompute = 0.0
    wall0 = time.perf_counter()

    def add(q, dq):  # pin.integrate, run by run (configurations on a manifold)
        return np.array([integ(model, q[b], dq[b]) for b in range(B)])

    step = batch_step(ctrls)

    with np.errstate(all="ignore"):
        chunk = chunk_for(ctrls, chunk)
        for base in range(0, n_ticks, chunk):
            stop = min(n_ticks, base + chunk)
            tp = time.perf_counter()
            if shared_ref:
                t, qa, vd, ad, qd = rec.reference(robot, trajs[0], base, stop, dt)
                refs = [(qa, vd, ad)] * B
                QDc, VDc = qd[:, None, :], vd[:, None, :]
            else:
                t = np.arange(base, stop) * dt
                refs = [tr.evaluate(t) for tr in trajs]
                QDc = np.stack([robot.configuration(r[0]) for r in refs], axis=1)
                VDc = np.stack([r[1] for r in refs], axis=1)
                rec.QD[base:stop], rec.VD[base:stop] = QDc, VDc
                rec.AD[base:stop] = np.stack([r[2] for r in refs], axis=1)
            step.features(t, refs)
            precompute += time.perf_counter() - tp
            for k in range(base, stop):
                j = k - base
                if vector_space:
                    np.subtract(QDc[j], Q, out=E)
                else:
                    for b in range(B):
                        E[b] = diff(model, Q[b], QDc[j, b % QDc.shape[1]])
                DE = VDc[j] - V
                FB, FF = step(j, E, DE, Q, V)
                tau = FB + FF
                if lim is not None:
                    tau = np.minimum(np.maximum(tau, nlim), lim)
                rec.Q[k] = Q
                rec.V[k] = V
                if not vector_space:
                    rec.E[k] = E
                rec.FB[k] = FB
                rec.FF[k] = FF
                if k % every_state == 0:
                    snaps.take(k, step.states)
                for _ in range(substeps):
                    if rk4:
                        a1 = fd(Q, V, tau, 0)
                        V2 = V + h2 * a1
                        a2 = fd(Q + h2 * V if vector_space else add(Q, h2 * V), V2, tau, 1)
                        V3 = V + h2 * a2
                        a3 = fd(Q + h2 * V2 if vector_space else add(Q, h2 * V2), V3, tau, 2)
                        V4 = V + h * a3
                        a4 = fd(Q + h * V3 if vector_space else add(Q, h * V3), V4, tau, 3)
                        s23 = V2 + V3
                        dq = h6 * (V + V4 + s23 + s23)
                        Q = Q + dq if vector_space else add(Q, dq)
                        s23 = a2 + a3
                        V = V + h6 * (a1 + a4 + s23 + s23)
                    else:
                        V = V + h * fd(Q, V, tau, 0)
                        Q = Q + h * V if vector_space else add(Q, h * V)
            rec.errors(base, stop)
            for b in np.flatnonzero((done == n_ticks) & rec.bad_runs(base, stop, vbound, Q, V)):
                bad = rec.first_bad(base, stop, vbound, Q[b], V[b], b=b)
                if bad is not None:
                    done[b] = bad[0]
                    bad_joint[b] = bad[1]
            if bar is not None:
                bar.update((stop - base) * dt)
            if (done < n_ticks).all():
                break
    if bar is not None:
        bar.close()
    step.finish()
    wall = time.perf_counter() - wall0
    results = []
    for b in range(B):
        n_done = int(done[b])
        status, message = "success", ""
        if n_done < n_ticks:
            status = "diverged"
            message = divergence_message(robot, n_done, dt, bad_joint[b], vbound)
        meta = run_meta(
            robot, ctrls[b], trajs[b], plants[b], dt, substeps, integrator, n_ticks, wall
        )
        meta["batch"] = {"size": B, "index": b}
        meta["precompute_s"] = precompute
        if lim is not None:
            meta["saturation"] = saturation_log(
                rec.FB[:n_done, b] + rec.FF[:n_done, b], lim[b], dt, robot
            )
        results.append(rec.result(n_done, status, message, meta, snaps.extras(n_done, b), b=b))
    return results


class _BatchDynamics:
    """Forward dynamics of B plants at once: ``(Q, V, TAU) (B, n) -> A (B, nv)``."""

    def __init__(self, plants: Sequence[Plant], B: int, threads: int) -> None:
        first = plants[0].robot
        self.shared = all(p.robot is first for p in plants)
        self.models = [p.robot.model for p in plants]
        self.datas = [p.robot.model.createData() for p in plants]
        self.threads = threads
        if self.shared:
            self.pool = pin.ModelPool(first.model, max(B, threads))
        # One output buffer per RK4 stage: the four accelerations are alive together.
        self.out = [np.empty((B, first.nv)) for _ in range(4)]
        self.friction = any(p.has_friction for p in plants)
        self.visc = np.array([p.viscous for p in plants])
        self.coul = np.array([p.coulomb for p in plants])
        self.eps = np.array([[p.coulomb_eps] for p in plants])

    def __call__(self, Q: np.ndarray, V: np.ndarray, tau: np.ndarray, stage: int) -> np.ndarray:
        if self.friction:
            tau = tau + friction_torque(self.visc, self.coul, self.eps, V)
        if self.shared:
            out = self.out[stage]
            pin.abaInParallel(self.threads, self.pool, Q.T, V.T, tau.T, out.T)
            return out
        return np.array(
            [pin.aba(m, d, q, v, t) for m, d, q, v, t in zip(self.models, self.datas, Q, V, tau)]
        )
