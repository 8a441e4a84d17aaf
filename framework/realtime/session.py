"""One arm and one controller on the wall clock, from an experiment's configuration.

:func:`serve_arm` is ``rbfnn arm``: the configuration's plant, sensing and actuation behind a
socket. :func:`control` is ``rbfnn control``: the configuration's controller and reference
against an arm at an address, or against one it spawns (a child ``rbfnn arm`` process), then
the two records merged into the :class:`~rbfnn.Result` that ``rbfnn run`` would write, and the
timing report (:func:`timing_report`).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..io import jsonable, write_json
from .arm import (
    CONTROL_PRIORITY,
    EXIT_AFTER,
    HELPER_PRIORITY,
    ArmLog,
    SimulatedArm,
    bind_socket,
    realtime_scheduling,
)
from .control import ArmLink, ControlLog, run_control
from .driver import Driver

if TYPE_CHECKING:
    from ..experiment import ExperimentConfig
    from ..result import Result

__all__ = [
    "serve_arm",
    "save_arm_log",
    "load_arm_log",
    "spawn_arm",
    "control",
    "ControlOutcome",
    "merge",
    "timing_report",
    "quantiles_us",
    "steal_seconds",
    "steal_since",
    "steal_share",
]

#: Seconds a controller waits for a spawned arm to say where it listens.
SPAWN_TIMEOUT = 60.0


def serve_arm(
    config: ExperimentConfig,
    listen: tuple[str, int],
    *,
    clock: str = "real",
    allow_remote: bool = False,
    out: Path | None = None,
    announce: Any = None,
    realtime: bool = True,
    exit_after: float = EXIT_AFTER,
) -> ArmLog:
    """Run the configuration's arm behind ``listen`` until its duration (see :mod:`.arm`).

    Parameters
    ----------
    config : ExperimentConfig
        Its robot, plant, sensing and actuation (the controller's options are unused).
    listen : (str, int)
        Port 0: any free one.
    clock : {"real", "virtual"}
    allow_remote : bool
    out : pathlib.Path, optional
        Where to write ``result.npz`` (the true state), ``link.npz`` and ``events.json``.
    announce : callable, optional
        ``announce(host, port)`` once bound (a spawning controller reads it).
    realtime : bool
        Ask for ``SCHED_FIFO`` (what was granted is in the log).
    exit_after : float
        s without a controller before the arm exits.
    """
    from ..experiment import build_plant, build_robot

    robot = build_robot(config)
    plant = build_plant(config, robot)
    sensing, actuation = config.loop()
    sock = bind_socket(*listen, allow_remote=allow_remote)
    arm = SimulatedArm(robot, plant, config.control_dt, sock, sensing=sensing,
                       actuation=actuation, substeps=config.substeps,
                       integrator=config.integrator, clock=clock, duration=config.duration,
                       exit_after=exit_after)  # fmt: skip
    if announce is not None:
        announce(*arm.address)
    sched = realtime_scheduling() if realtime and clock == "real" else {"policy": "default"}
    import gc

    gc.disable()  # a collection on the tick path costs milliseconds
    try:
        log = arm.serve()
    finally:
        gc.enable()
        sock.close()
    log.scheduling = sched
    if out is not None:
        save_arm_log(log, robot, config, out)
    return log


def save_arm_log(log: ArmLog, robot, config: ExperimentConfig, out: Path) -> None:
    """``out/result.npz`` (the true state as a :class:`~rbfnn.Result`, with no reference),
    ``out/link.npz`` (sequence numbers, modes, round trips, the arm's own send lag) and
    ``out/events.json``."""
    from ..io import atomic_writer
    from ..result import Result

    out.mkdir(parents=True, exist_ok=True)
    n, nq, nv = len(log.t), robot.nq, robot.nv
    nan_q, nan_v = np.full((n, nq), np.nan), np.full((n, nv), np.nan)
    res = Result(log.t, log.q, log.v, nan_q, nan_v, nan_v.copy(), nan_v.copy(),
                 np.zeros((n, nv)), np.zeros((n, nv)), status="success",
                 message=log.counters.get("stop", ""),
                 meta={"robot": robot.name, "control_dt": config.control_dt, "source": "arm",
                       "experiment": config.to_dict()},
                 tau_applied=log.tau)  # fmt: skip
    res.save(out / "result.npz")
    with atomic_writer(out / "link.npz") as f:
        np.savez(f, t=log.t, q=log.q, v=log.v, tau=log.tau, mode=log.mode, seq=log.seq,
                 round_trip=log.round_trip, send_lag=log.send_lag)  # fmt: skip
    write_json(out / "events.json", {"events": log.events, "counters": log.counters,
                                     "scheduling": log.scheduling})  # fmt: skip


def load_arm_log(folder: Path) -> ArmLog:
    """What :func:`save_arm_log` wrote."""
    with np.load(folder / "link.npz") as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads((folder / "events.json").read_text())
    return ArmLog(arrays["t"], arrays["q"], arrays["v"], arrays["tau"], arrays["mode"],
                  arrays["seq"], arrays["round_trip"],
                  arrays.get("send_lag", np.full(len(arrays["t"]), np.nan)),
                  doc["events"], doc["counters"],
                  doc.get("scheduling", {}))  # fmt: skip


def spawn_arm(config: ExperimentConfig, out: Path, *, clock: str = "real",
              extra: float = 5.0) -> tuple[subprocess.Popen, tuple[str, int]]:  # fmt: skip
    """Start ``rbfnn arm`` for ``config`` on a free loopback port; the process and its address.

    The child runs ``extra`` s of arm time past the configuration's duration, so that the
    controller's last command is answered.

    Raises
    ------
    rbfnn.errors.ParameterError
        The child did not say where it listens within :data:`SPAWN_TIMEOUT` s (its error, if
        it printed one, is in the message).
    """
    out.mkdir(parents=True, exist_ok=True)
    cfg = config.replace(duration=config.duration + extra)
    fd, name = tempfile.mkstemp(suffix=".json", prefix="rbfnn-arm-")
    with os.fdopen(fd, "w") as f:
        json.dump(cfg.to_dict(), f)
    cmd = [sys.executable, "-m", "rbfnn.cli", "arm", "--from-config", name, "--listen",
           "127.0.0.1:0", "--clock", clock, "--out", str(out), "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.monotonic() + SPAWN_TIMEOUT
        line = ""
        while time.monotonic() < end:
            line = proc.stdout.readline()
            if line.startswith("rbfnn arm: listening on "):
                host, port = line.rsplit(" ", 1)[1].strip().rsplit(":", 1)
                return proc, (host, int(port))
            if proc.poll() is not None:
                break
        err = proc.stderr.read() if proc.poll() is not None else ""
        proc.kill()
        raise ParameterError(f"The spawned arm did not start: {(err or line).strip()}")
    finally:
        # The child has read its configuration once it listens (or it has failed).
        with contextlib.suppress(OSError):
            os.unlink(name)


@dataclass
class ControlOutcome:
    """What :func:`control` ran: the controller's log, the arm's (when it was spawned, or
    given), the merged result and the timing report."""

    control: ControlLog
    arm: ArmLog | None
    result: Result | None
    timing: dict[str, Any]
    welcome: Any
    supervisor: dict[str, Any] | None = None
    guard: dict[str, Any] | None = None
    #: The reference's clearance, checked before the arm moves, and the path's after
    #: (:meth:`rbfnn.experiment.Experiment.clearance`).
    clearance: dict[str, Any] | None = None


def control(
    config: ExperimentConfig,
    *,
    arm: tuple[str, int] | None = None,
    clock: str = "real",
    out: Path | None = None,
    recover: bool = False,
    live: Any = None,
    resume: Path | None = None,
) -> ControlOutcome:
    """The configuration's controller against an arm (``arm``), or against one it spawns.

    Parameters
    ----------
    config : ExperimentConfig
    arm : (str, int), optional
        A running arm's address; None: spawn one (its files go to ``out/arm``).
    clock : {"real", "virtual"}
        The spawned arm's clock.
    out : pathlib.Path, optional
        Where the merged ``result.npz``, ``metrics.json``, ``timing.json`` and ``run.json``
        go.
    recover : bool
        Ask a faulted arm to recover and go on.
    live : callable, optional
        As :func:`~.control.run_control` takes it.
    resume : pathlib.Path, optional
        A folder of checkpoints (an earlier run's ``out/checkpoints``): start from the newest
        one the supervisor marked good, after a run-in (:mod:`.run_in`) onto the reference at
        the checkpoint's phase. A spawned arm stands at rest where the run-in starts; a
        running arm (``arm``, faulted after its controller was lost) is recovered, and the
        run-in starts where it stands.
        With ``out``, this run's checkpoints go to ``out/checkpoints``.
    """
    from ..experiment import build
    from .checkpoint import load_checkpoint
    from .run_in import run_in

    ckpt = None if resume is None else load_checkpoint(resume)
    exp = build(config)
    # The reference is checked against the floor and the arm itself before the arm moves.
    clearance = exp.clearance_doc()
    proc = None
    arm_dir = None
    if arm is None:
        arm_dir = (out if out is not None else Path(tempfile.mkdtemp(prefix="rbfnn-"))) / "arm"
        proc, arm = spawn_arm(config, arm_dir, clock=clock)
    link = ArmLink(exp.robot, arm)
    try:
        ramp = None
        phase = 0.0 if ckpt is None else ckpt.tick * config.control_dt
        if ckpt is None:
            welcome = link.hello(exp.trajectory.evaluate([0.0])[0][0])
        elif proc is not None:
            # The spawned arm stands at rest where the run-in starts, which brings the
            # reference up to its speed at the checkpoint's phase.
            ramp = run_in(exp.nominal, exp.trajectory, phase, config.control_dt)
            welcome = link.hello(exp.nominal.angles(ramp.start[None])[0])
        else:
            # A running arm (braked and faulted after a crash) stays where it is: the run-in
            # starts from the configuration it reports.
            welcome = link.hello(exp.trajectory.evaluate([phase])[0][0])
            first = link.receive(max(1.0, 50 * welcome.dt))
            if first is None:
                raise ParameterError(
                    f"The arm at {arm[0]}:{arm[1]} sent no state after its welcome."
                )
            ramp = run_in(exp.nominal, exp.trajectory, phase, config.control_dt,
                          q_start=np.asarray(first["q"], dtype=float))  # fmt: skip
            recover = True
        if abs(welcome.dt - config.control_dt) > 1e-12:
            raise ParameterError(
                f"The arm runs at {1 / welcome.dt:g} Hz; the controller was set for "
                f"{1 / config.control_dt:g} Hz (--rate)."
            )
        driver = Driver(exp.nominal, exp.controller, exp.trajectory, welcome.dt,
                        lag=None if welcome.lag.ideal else welcome.lag,
                        checkpoint=None if out is None else out / "checkpoints",
                        resume=ckpt, max_misses=welcome.max_misses,
                        run_in=ramp)  # fmt: skip
        import gc

        # The field's real-time practice where the OS grants it: a FIFO priority, and no
        # garbage collection on the tick path.
        sched = {"policy": "default"}
        if clock == "real":
            sched = realtime_scheduling(priority=CONTROL_PRIORITY)
            if sched["policy"] != "default":
                driver.schedule_helpers(HELPER_PRIORITY)
                sched["helpers"] = HELPER_PRIORITY
        gc.disable()
        steal0, wall0 = steal_seconds(), time.perf_counter()
        try:
            log = run_control(link, driver, config.duration, recover=recover, live=live)
        finally:
            gc.enable()
            driver.close()
        steal = steal_since(steal0, wall0)
        log.counters["scheduling"] = sched
        if steal is not None:
            log.counters["host_steal"] = steal
    finally:
        link.close()
    arm_log = None
    if proc is not None:
        try:
            proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            proc.kill()
        if (arm_dir / "link.npz").exists():
            arm_log = load_arm_log(arm_dir)
    result = None if arm_log is None else merge(arm_log, log, exp)
    sup = exp.controller.summary() if hasattr(exp.controller, "trips_") else None
    if result is not None and sup is not None:
        result.meta["supervisor"] = sup
    guard = driver.watch.summary()
    if result is not None and guard is not None:
        result.meta["guard"] = guard
    timing = timing_report(log, arm_log)
    if result is not None and len(result.t):
        clearance = exp.clearance_doc(result)
    if out is not None:
        _write(out, exp, result, timing, log, arm_log, sup, driver, guard, clearance)
    return ControlOutcome(log, arm_log, result, timing, welcome, sup, guard, clearance)


def merge(arm_log: ArmLog, log: ControlLog, exp) -> Result:
    """The arm's true state and the controller's records, tick by tick (by sequence number):
    the :class:`~rbfnn.Result` of the ticks both have."""
    from ..result import Result

    robot = exp.robot
    idx = {int(s): i for i, s in enumerate(arm_log.seq)}
    rows = [(idx[int(s)], i) for i, s in enumerate(log.seq) if int(s) in idx]
    a = np.array([r[0] for r in rows], dtype=int)
    c = np.array([r[1] for r in rows], dtype=int)
    q, v = arm_log.q[a], arm_log.v[a]
    qd, vd = log.q_des[c], log.v_des[c]
    ad = exp.trajectory.evaluate(log.t[c])[2] if len(c) else np.zeros((0, robot.nv))
    e = np.array([robot.difference(qi, qdi) for qi, qdi in zip(q, qd, strict=True)]).reshape(
        len(c), robot.nv
    )
    meta = {
        "robot": robot.name,
        "control_dt": exp.config.control_dt,
        "source": "wall clock",
        "experiment": exp.config.to_dict(),
        "controller": exp.controller.params(),
    }
    return Result(log.t[c], q, v, qd, vd, ad, e, log.tau_fb[c], log.tau_ff[c], meta=meta,
                  q_meas=log.q_meas[c], v_meas=log.v_meas[c],
                  tau_applied=arm_log.tau[a])  # fmt: skip


def steal_seconds() -> float | None:
    """CPU time the hypervisor has taken from this machine's virtual CPUs since boot, s
    (summed over the CPUs; the ``steal`` column of ``/proc/stat``), or None where the OS does
    not say. Read before and after a run, it tells a loop that missed because its machine was
    not running from one that missed on its own: a virtual CPU that is not running answers no
    packet, whatever its scheduling."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def steal_since(steal0: float | None, wall0: float) -> dict[str, Any] | None:
    """The host's steal since :func:`steal_seconds` gave ``steal0`` at ``time.perf_counter()``
    ``wall0``: ``s`` (CPU time taken), ``wall_s`` (wall time since) and ``cpus``; None where the
    OS does not say."""
    steal1 = steal_seconds()
    if steal0 is None or steal1 is None:
        return None
    return {"s": steal1 - steal0, "wall_s": time.perf_counter() - wall0,
            "cpus": os.cpu_count() or 1}  # fmt: skip


def steal_share(steal: dict[str, Any]) -> float:
    """The share of the machine's CPU time its host took (:func:`steal_since`'s)."""
    return steal["s"] / max(steal["wall_s"] * steal["cpus"], 1e-9)


def quantiles_us(x: np.ndarray) -> dict[str, float]:
    """``p50``, ``p99``, ``p999`` and ``max`` of the finite values of ``x`` (s), in us."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)] * 1e6
    if not len(x):
        return {"p50": float("nan"), "p99": float("nan"), "p999": float("nan"), "max": float("nan")}
    return {"p50": float(np.percentile(x, 50)), "p99": float(np.percentile(x, 99)),
            "p999": float(np.percentile(x, 99.9)), "max": float(x.max())}  # fmt: skip


def timing_report(log: ControlLog, arm_log: ArmLog | None) -> dict[str, Any]:
    """``success_rate`` (the running ticks whose command arrived in time), ``round_trip_us``,
    ``compute_us``, the missed, late and refused counts of both ends, ``host_steal`` (where
    the OS says: the CPU time the hypervisor took from this machine while the controller ran,
    s, and its share of the machine's CPU time, :func:`steal_seconds`), and the simulated arm's
    own lateness: ``arm_send_lag_us`` (how late it sent its states after their ticks) and
    ``arm_late`` (its states sent more than half a period late, at each of which its clock
    slipped, the misses among them, and the wall time they lost in ms)."""
    out: dict[str, Any] = {"compute_us": quantiles_us(log.compute), "stop": log.counters["stop"],
                           "controller_scheduling": log.counters.get("scheduling", {}),
                           "controller_refused": dict(log.counters.get("refused", {})),
                           "late_chunks": log.counters.get("late_chunks", 0)}  # fmt: skip
    steal = log.counters.get("host_steal")
    if steal is not None:
        out["host_steal"] = {"s": steal["s"], "share": steal_share(steal)}
    if arm_log is not None:
        from .protocol import RUNNING

        # The ticks the controller was there for: running, up to the last state it answered.
        last = int(log.seq[-1]) if len(log.seq) else -1
        running = (arm_log.mode == RUNNING) & (arm_log.seq <= last)
        rt = arm_log.round_trip[running]
        ticks = int(running.sum())
        lag = arm_log.send_lag[running]
        dt = float(np.median(np.diff(arm_log.t))) if len(arm_log.t) > 1 else float("nan")
        late = lag > 0.5 * dt
        out.update({
            "arm_send_lag_us": quantiles_us(lag[np.isfinite(lag)]),
            "arm_late": {"ticks": int(late.sum()), "missed": int((late & ~np.isfinite(rt)).sum()),
                         "lost_ms": 1e3 * float(np.nansum(np.where(late, lag, 0.0)))},
            "ticks": ticks,
            "success_rate": float(np.isfinite(rt).mean()) if ticks else float("nan"),
            "round_trip_us": quantiles_us(rt),
            "missed": int(arm_log.counters.get("missed", 0)),
            "late": int(arm_log.counters.get("late", 0)),
            "arm_refused": dict(arm_log.counters.get("refused", {})),
            "scheduling": arm_log.scheduling,
        })  # fmt: skip
    return out


def _write(out: Path, exp, result, timing, log: ControlLog, arm_log, sup, driver, guard,
           clearance=None) -> None:  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "timing.json", jsonable(timing))
    files = {"timing": str(out / "timing.json")}
    if result is not None:
        files["result"] = str(result.save(out / "result.npz"))
        doc = exp.metrics_doc(result) if len(result.t) else {}
        if doc:
            doc["clearance"] = clearance
        write_json(out / "metrics.json", doc)
        files["metrics"] = str(out / "metrics.json")
    write_json(out / "run.json", {"config": exp.config.to_dict(), "source": "wall clock",
                                  "events": log.events, "counters": log.counters,
                                  "arm_events": None if arm_log is None else arm_log.events,
                                  "supervisor": sup, "guard": guard, "clearance": clearance,
                                  "periods": driver.period,
                                  "run_in_s": driver.run_in_ticks * driver.dt,
                                  "resumed_at_tick": driver.offset,
                                  "checkpoints": None if driver.writer is None
                                  else driver.writer.written,
                                  "files": files})  # fmt: skip
