"""``rbfnn bench speed``: the framework's time per step against Pinocchio's ABA alone.

Everything is measured side by side in one process, interleaved over several rounds, and
reported as medians: the machines this runs on are shared and noisy, so a ratio taken in one
run says more than an absolute time. Each ratio is taken within a round (a step against the ABA
timed just before it) and the median of those is reported.

The headline step figures (``step_rk4_us``, ``step_ratio_rk4``, ``step_euler_us``) are the
1 kHz closed-loop tick with PD, the simplest real controller, as in the peers' loops: they
measure the simulator. The same tick with RBFNN-O, and with the plant alone, are in
``details``; the RBFNN-O call alone is the controller latency.

When MuJoCo or Drake is installed, their Python loops with the same PD controller on the same
arm (:mod:`rbfnn.bench.peers`) are timed in the same rounds as the step-robot ticks, and
``details.peers`` gives, per peer, its step time, rbfnn's RK4 tick with PD against it, and
rbfnn's four ABA calls alone against it (the floor of any tick made of four Python ``pin.aba``
calls), each ratio the median of the rounds' ratios.

With MuJoCo installed, rbfnn's own tick with PD on the MuJoCo plant (``Plant(...,
engine="mujoco")``, MuJoCo's RK4 at 1 ms) is timed in the same rounds too: ``details.<robot>``
gives ``step_mujoco_rk4_pd_us`` and ``ratio_mujoco_rk4_pd``, the median of the rounds' MuJoCo
tick against the Pinocchio plant's tick with PD.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..controllers import Controller
from ..realtime.arm import CONTROL_PRIORITY, HELPER_PRIORITY
from .peers import PEERS, installed_peers, peer_run
from .reference import reference_for

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = [
    "ZeroTorque",
    "measure_speed",
    "TICKS",
    "MUJOCO_TICK",
    "mujoco_installed",
    "tick_series",
    "tick_figures",
    "peer_figures",
    "latency_figures",
    "batch_figures",
    "aba_us",
    "step_us",
    "controller_latency",
    "batch_controllers",
    "batch_throughput",
    "format_speed",
]


#: Controller calls timed per round of ``rbfnn bench speed``.
LATENCY_CALLS = 20000


def aba_us(robot, calls: int = 20000, seed: int = 0) -> float:
    """Mean time of one ``pin.aba`` call from Python at random states, microseconds."""
    rng = np.random.default_rng(seed)
    qs = [robot.random_configuration(rng) for _ in range(64)]
    vs = [rng.normal(size=robot.nv) for _ in range(64)]
    taus = [rng.normal(size=robot.nv) for _ in range(64)]
    m, d, aba = robot.model, robot.data, pin.aba
    t0 = time.perf_counter()
    for k in range(calls):
        i = k & 63
        aba(m, d, qs[i], vs[i], taus[i])
    return (time.perf_counter() - t0) / calls * 1e6


class ZeroTorque(Controller):
    """A controller that commands no torque: the simulation loop with the plant alone."""

    name = "zero"

    def _setup(self, robot, trajectory, dt):
        self._z = np.zeros(robot.nv)

    def step(self, e, de, q, v, feat):
        return self._z, self._z


def step_us(
    robot,
    controller: str | Controller | type[Controller] = "rbfnn-o",
    *,
    integrator: str = "rk4",
    dt: float = 1e-3,
    seconds: float = 1.0,
    traj=None,
    engine: str = "pinocchio",
) -> float:
    """Simulation loop time per closed-loop control tick (one plant step), microseconds.

    ``engine="mujoco"``: the plant is MuJoCo's (its RK4), on an MJCF written from ``robot``.
    """
    from ..controllers import make_controller
    from ..simulator import Plant, simulate

    ctrl = make_controller(controller)
    res = simulate(
        robot,
        ctrl,
        traj or reference_for(robot),
        seconds,
        control_dt=dt,
        integrator=integrator,
        plant=None if engine == "pinocchio" else Plant(robot, engine=engine),
    )
    return res.meta["wall_s"] / len(res) * 1e6


def controller_latency(
    robot,
    *,
    m: int = 50,
    dt: float = 1e-3,
    calls: int = LATENCY_CALLS,
    warmup_s: float = 10.0,
    traj=None,
) -> np.ndarray:
    """Latencies of RBFNN-O controller calls in a closed loop, as a hardware loop makes them.

    The controller first learns for ``warmup_s`` in :func:`rbfnn.simulate`; then a loop calls
    ``ctrl(t, q, v, q_d, v_d, a_d)`` (error on the manifold, Gaussian layer, output and
    learning step) every ``dt`` while the engine's semi-implicit Euler plant
    (:func:`rbfnn.engine.integrators.hold_step`, one substep) moves the arm, and times the call
    alone.

    Returns
    -------
    numpy.ndarray, shape (calls,)
        Microseconds per call.
    """
    from ..controllers import RBFNN
    from ..engine.integrators import hold_step
    from ..engine.plant import Plant, PlantStep
    from ..simulator import simulate

    traj = traj or reference_for(robot)
    ctrl = RBFNN(centers="kmeans", m=m)
    res = simulate(robot, ctrl, traj, warmup_s, control_dt=dt)
    t = warmup_s + np.arange(calls) * dt
    qd, vd, ad = traj.evaluate(t)
    q, v = res.q[-1].copy(), res.v[-1].copy()
    plant = PlantStep([Plant(robot)], batched=False)
    plant_step = hold_step("euler", plant.accel, plant.add, dt, 1, v.shape)
    lat = np.empty(calls)
    clock = time.perf_counter_ns
    for k in range(calls):
        t0 = clock()
        tau = ctrl(t[k], q, v, qd[k], vd[k], ad[k])
        lat[k] = clock() - t0
        q, v = plant_step(q, v, tau)
    return lat / 1e3


def update_latency(robot, *, calls: int = 20000, dt: float = 1e-3, warmup_s: float = 10.0,
                   fifo: bool = False, paced: bool = True, helpers: int | None = HELPER_PRIORITY,
                   ) -> tuple[np.ndarray, str]:  # fmt: skip
    """Latencies of :meth:`rbfnn.realtime.driver.Driver.update` with RBFNN-O in a closed loop,
    as a user's own driver loop (a libfranka callback) makes them, microseconds (calls,).

    The controller first learns for ``warmup_s`` s in :func:`rbfnn.simulate`; a
    :class:`~rbfnn.realtime.driver.Driver` then takes its learned state and is called every
    ``dt`` of a semi-implicit Euler plant, the call alone timed. With ``paced`` the calls are
    paced at ``dt`` on the wall clock, sleeping to each deadline, as an arm's callback comes:
    each call then also pays for waking up (a core back from idle, caches gone cold), and the
    driver's helper threads (the features of the ticks ahead, the guard's blocks) have the
    time between calls that they have in a real loop. Without, the calls follow each other,
    and the figures are the code's own cost. With ``fifo`` the calls run under ``SCHED_FIFO``
    where the OS grants it (the policy used is returned beside the times), with the collector
    off, as ``rbfnn control`` runs them, and the driver's helper threads at the FIFO priority
    ``helpers`` (None: left at the default scheduling).
    """
    from ..controllers import RBFNN
    from ..engine.integrators import hold_step
    from ..engine.plant import Plant, PlantStep
    from ..realtime.driver import Driver
    from ..simulator import simulate

    traj = reference_for(robot)
    ctrl = RBFNN(centers="kmeans")
    res = simulate(robot, ctrl, traj, warmup_s, control_dt=dt)
    learned = ctrl.state()
    driver = Driver(robot, RBFNN(centers="kmeans"), traj, dt)
    driver.ctrl.set_state(learned)
    plant = PlantStep([Plant(robot)], batched=False)
    plant_step = hold_step("euler", plant.accel, plant.add, dt, 1, (robot.nv,))
    loop = {"q": res.q[-1].copy(), "v": res.v[-1].copy(), "tau": None}

    def timed(k: int) -> None:
        loop["tau"] = driver.update(k * dt, loop["q"], loop["v"])

    def between(k: int) -> None:
        loop["q"], loop["v"] = plant_step(loop["q"], loop["v"], loop["tau"])

    def on_fifo() -> None:
        if helpers is not None:
            driver.schedule_helpers(helpers)

    try:
        return paced_calls(timed, between, calls=calls, dt=dt, fifo=fifo, paced=paced,
                           on_fifo=on_fifo)  # fmt: skip
    finally:
        driver.close()


def paced_calls(timed: Callable[[int], Any], between: Callable[[int], Any] | None = None, *,
                calls: int, dt: float, fifo: bool, paced: bool,
                on_fifo: Callable[[], Any] | None = None) -> tuple[np.ndarray, str]:  # fmt: skip
    """The wall times of ``timed(k)`` for ``k`` in ``range(calls)``, microseconds (calls,), and
    the scheduling policy they ran under.

    ``between(k)`` runs after each timed call, untimed. With ``paced`` each call starts at its
    deadline, ``dt`` after the last, the loop sleeping to it; with ``fifo`` the calls run under
    ``SCHED_FIFO`` where the OS grants it (``on_fifo()`` is called once it is granted, and the
    caller's policy comes back at the end), and always with the collector off.
    """
    import gc
    import os

    from ..realtime.arm import realtime_scheduling

    before = os.sched_getscheduler(0) if hasattr(os, "sched_getscheduler") else None
    policy = realtime_scheduling(priority=CONTROL_PRIORITY)["policy"] if fifo else "default"
    if policy != "default" and on_fifo is not None:
        on_fifo()
    lat = np.empty(calls)
    clock = time.perf_counter_ns
    step_ns = int(round(dt * 1e9))
    gc.disable()
    try:
        deadline = clock()
        for k in range(calls):
            t0 = clock()
            timed(k)
            lat[k] = clock() - t0
            if between is not None:
                between(k)
            deadline += step_ns
            wait = deadline - clock()
            if paced and wait > 0:
                time.sleep(wait * 1e-9)
    finally:
        gc.enable()
        if before is not None and policy != "default":
            os.sched_setscheduler(0, before, os.sched_param(0))
    return lat / 1e3, policy


def floor_latency(length_us: float, *, calls: int = 20000, dt: float = 1e-3,
                  fifo: bool = False, paced: bool = True) -> np.ndarray:  # fmt: skip
    """The machine's own stretch of a call: ``calls`` calls that each spin ``length_us`` us on
    the wall clock, with no rbfnn and no memory traffic in them, paced (or not) and scheduled as
    :func:`update_latency` runs ``Driver.update``; their wall times, microseconds (calls,).

    What is above ``length_us`` is time the OS and the machine took from a call of that length
    (interrupts, another task, a virtual CPU descheduled by its host): the floor under the
    p99.9 of any call of that median on the same machine and day.
    """
    clock = time.perf_counter_ns
    spin = int(round(length_us * 1e3))

    def timed(k: int) -> None:
        t0 = clock()
        while clock() - t0 < spin:
            pass

    return paced_calls(timed, calls=calls, dt=dt, fifo=fifo, paced=paced)[0]


def update_figures(robot: Robot, calls: int = 20000) -> dict[str, Any]:
    """p50 and p99.9 of ``Driver.update`` (RBFNN-O) under the default scheduling and under
    ``SCHED_FIFO`` (None where the OS refuses it), microseconds, one pass each, paced at the
    control rate (``default``, ``fifo``) and unpaced (``default_unpaced``, ``fifo_unpaced``;
    see :func:`update_latency`). Beside each, ``floor_p999_us``: the p99.9 of a call that
    only spins for that case's p50, run right after it the same way (:func:`floor_latency`),
    the machine's own floor for such a call."""
    out: dict[str, Any] = {"robot": robot.name, "calls": calls}
    cases = (("default", False, True), ("fifo", True, True),
             ("default_unpaced", False, False), ("fifo_unpaced", True, False))  # fmt: skip
    for key, fifo, paced in cases:
        lat, policy = update_latency(robot, calls=calls, fifo=fifo, paced=paced)
        granted = (policy != "default") == fifo
        p50 = float(np.percentile(lat, 50))
        floor = floor_latency(p50, calls=calls, fifo=fifo, paced=paced) if granted else None
        out[key] = {
            "policy": policy,
            "p50_us": p50 if granted else None,
            "p999_us": float(np.percentile(lat, 99.9)) if granted else None,
            "max_us": float(lat.max()) if granted else None,
            "floor_p999_us": None if floor is None else float(np.percentile(floor, 99.9)),
        }
    return out


def batch_controllers(B: int) -> list[Controller]:
    """The B RBFNN-O runs of the batch figure: K-means seeds and widths differ, so each run has
    its own centres; run 0 is also the sequential run the batch is compared with."""
    from ..controllers import RBFNN

    return [
        RBFNN(centers="kmeans", m=20, seed=b, n_init=1, sigma=0.8 + 0.4 * b / B) for b in range(B)
    ]


def batch_throughput(
    robot,
    B: int = 64,
    *,
    dt: float = 1e-3,
    seconds: float = 0.5,
    threads: int | None = None,
    traj=None,
) -> float:
    """Robot-steps per second of :func:`rbfnn.batch.simulate_batch` with the B RBFNN-O runs of
    :func:`batch_controllers` (``threads`` of ``abaInParallel``; default: the usable cores)."""
    from rbfnn.batch import simulate_batch
    from rbfnn.parallel import default_jobs

    out = simulate_batch(
        robot,
        batch_controllers(B),
        traj or reference_for(robot),
        seconds,
        control_dt=dt,
        threads=threads or default_jobs(),
    )
    return B * len(out[0]) / out[0].meta["wall_s"]


def _round_ratio(steps: list[float], abas: list[float], calls: int) -> float:
    """Median over rounds of ``step / (calls * aba)``, each step against its round's ABA."""
    return statistics.median(s / (calls * a) for s, a in zip(steps, abas, strict=True))


#: The ticks timed for each robot of ``rbfnn bench speed``: name -> (controller, integrator,
#: ABA calls per tick).
TICKS = {
    "rk4_plant": (ZeroTorque, "rk4", 4),
    "rk4_pd": ("pd", "rk4", 4),
    "rk4_rbfnn_o": ("rbfnn-o", "rk4", 4),
    "euler_pd": ("pd", "euler", 1),
    "euler_rbfnn_o": ("rbfnn-o", "euler", 1),
}


#: The tick with PD on the MuJoCo plant, timed beside :data:`TICKS` when MuJoCo is installed.
MUJOCO_TICK = "mujoco_rk4_pd"


def mujoco_installed() -> bool:
    """Whether the MuJoCo plant can run here (the ``mujoco`` extra imports)."""
    from ..engine.mujoco_plant import require_mujoco
    from ..errors import ParameterError

    try:
        require_mujoco()
    except ParameterError:
        return False
    return True


def tick_series(
    robot: Robot,
    traj: PeriodicTrajectory,
    peers: list[str],
    *,
    rounds: int,
    seconds: float,
    mujoco: bool = False,
) -> dict[str, list[float]]:
    """Each round's ABA time, then each tick of :data:`TICKS` (and, with ``mujoco``, the tick
    with PD on the MuJoCo plant, :data:`MUJOCO_TICK`), then each peer's step.

    Parameters
    ----------
    robot : Robot
        The arm.
    traj : PeriodicTrajectory
        Its reference.
    peers : list of str
        Keys of :data:`rbfnn.bench.peers.PEERS` to time in the same rounds.
    rounds : int
        Interleaved rounds.
    seconds : float
        Simulated seconds per tick measurement (the peers' at least 1 s).
    mujoco : bool
        Also time rbfnn's tick with PD on the MuJoCo plant.

    Returns
    -------
    dict
        ``"aba"``, each key of :data:`TICKS` (and :data:`MUJOCO_TICK`) and each peer ->
        ``rounds`` times, microseconds.
    """
    keys = ("aba", *TICKS, *((MUJOCO_TICK,) if mujoco else ()), *peers)
    series: dict[str, list[float]] = {k: [] for k in keys}
    for _ in range(rounds):
        series["aba"].append(aba_us(robot))
        for key, (ctrl, integ, _) in TICKS.items():
            series[key].append(step_us(robot, ctrl, integrator=integ, seconds=seconds, traj=traj))
        if mujoco:
            series[MUJOCO_TICK].append(
                step_us(robot, "pd", seconds=seconds, traj=traj, engine="mujoco")
            )
        for key in peers:
            series[key].append(peer_run(key, robot, seconds=max(seconds, 1.0))[0])
    return series


def tick_figures(series: dict[str, list[float]], nv: int) -> dict[str, Any]:
    """The medians of :func:`tick_series`: ``aba_us``, and per tick ``step_<key>_us`` and
    ``ratio_<key>`` (the median of the rounds' tick / (its ABA calls x that round's ABA)); for
    the MuJoCo plant's tick, ``ratio_mujoco_rk4_pd`` is against the Pinocchio plant's tick with
    PD in the same round."""
    det: dict[str, Any] = {"nv": nv, "aba_us": statistics.median(series["aba"])}
    for key, (_, _, calls) in TICKS.items():
        det[f"step_{key}_us"] = statistics.median(series[key])
        det[f"ratio_{key}"] = _round_ratio(series[key], series["aba"], calls)
    if MUJOCO_TICK in series:
        det[f"step_{MUJOCO_TICK}_us"] = statistics.median(series[MUJOCO_TICK])
        det[f"ratio_{MUJOCO_TICK}"] = _round_ratio(series[MUJOCO_TICK], series["rk4_pd"], 1)
    return det


def peer_figures(series: dict[str, list[float]], peers: list[str], robot: str) -> dict[str, Any]:
    """Per peer of :func:`tick_series`: its median step (us), and rbfnn's RK4 tick with PD and
    its four ABA calls alone against that step, each ratio the median of the rounds'."""
    return {
        key: {
            "robot": robot,
            "label": PEERS[key][1],
            "step_us": statistics.median(series[key]),
            "rbfnn_ratio": statistics.median(
                r / p for r, p in zip(series["rk4_pd"], series[key], strict=True)
            ),
            "four_aba_ratio": statistics.median(
                4 * a / p for a, p in zip(series["aba"], series[key], strict=True)
            ),
        }
        for key in peers
    }


def latency_figures(robot: Robot, rounds: int) -> dict[str, Any]:
    """p50 and p99 of the RBFNN-O call (m = 50) over one closed loop of ``rounds`` x
    :data:`LATENCY_CALLS` calls, each the median of the rounds' percentiles (microseconds).

    Each stretch of :data:`LATENCY_CALLS` calls is a round, so that a burst of load from
    elsewhere moves one round's tail, not the figure. Returns ``p50_us``, ``p99_us`` and the
    ``details`` of ``details.controller``.
    """
    lat = controller_latency(robot, calls=LATENCY_CALLS * rounds)
    per_round = np.percentile(np.array_split(lat, rounds), [50, 99], axis=1)  # (2, rounds)
    return {
        "p50_us": float(np.median(per_round[0])),
        "p99_us": float(np.median(per_round[1])),
        "details": {
            "robot": robot.name,
            "m": 50,
            "calls": len(lat),
            "p99_us_by_round": per_round[1].round(2).tolist(),
            "max_us": float(lat.max()),
        },
    }


def batch_figures(
    robot: Robot, traj: PeriodicTrajectory, *, rounds: int, seconds: float, batch: int
) -> dict[str, Any]:
    """The batch of :func:`batch_controllers` against its run 0 alone (``details.batch``).

    Each round times run 0 alone for ``seconds``, then the batch for ``seconds / 2``: the
    same controllers side by side; ``speedup`` is the median of the rounds' throughput ratios.
    """
    seq, bat = [], []
    for _ in range(rounds):
        alone = batch_controllers(batch)[0]
        seq.append(1e6 / step_us(robot, alone, seconds=seconds, traj=traj))
        bat.append(batch_throughput(robot, batch, seconds=seconds / 2, traj=traj))
    ratios = [b / s for b, s in zip(bat, seq, strict=True)]
    return {
        "speedup": statistics.median(ratios),
        "details": {
            "B": batch,
            "robot_steps_per_s": statistics.median(bat),
            "sequential_per_s": statistics.median(seq),
            "speedup_by_round": [round(x, 2) for x in ratios],
        },
    }


def measure_speed(
    *,
    step_robot: str = "ur5",
    controller_robot: str = "panda",
    rounds: int = 5,
    seconds: float = 1.0,
    batch: int = 64,
    paper: bool = True,
    log: Callable[[str], Any] = print,
) -> dict[str, Any]:
    """All the figures of ``rbfnn bench speed``.

    Parameters
    ----------
    step_robot : str
        Robot for the ABA, step and batch figures (registry name).
    controller_robot : str
        Robot for the controller latency (RBFNN-O, m = 50).
    rounds : int
        Interleaved rounds; medians are reported.
    seconds : float
        Simulated seconds per step measurement (1 kHz).
    batch : int
        Batch size of the throughput comparison.
    paper : bool
        Also time the paper experiment end to end.
    log : callable
        Progress messages.

    Returns
    -------
    dict
        The JSON figures (``aba_us``, ``step_rk4_us``, ``step_ratio_rk4``, ``step_euler_us``,
        ``controller_p50_us``, ``controller_p99_us``, ``update_p50_us``, ``update_p999_us``,
        ``update_fifo_p50_us``, ``update_fifo_p999_us`` (None where ``SCHED_FIFO`` is not
        granted; paced at the control rate), ``update_unpaced_fifo_p999_us``,
        ``update_fifo_floor_p999_us`` (the machine's p99.9 for a bare spin of the paced FIFO
        p50, :func:`floor_latency`),
        ``batch_speedup_64``, ``paper_s``) and a ``details`` dict with the rest.
    """
    from rbfnn.robots import load

    out: dict[str, Any] = {}
    details: dict[str, Any] = {"rounds": rounds}
    robots = {name: load(name) for name in dict.fromkeys((step_robot, controller_robot))}
    refs = {name: reference_for(robot) for name, robot in robots.items()}
    mujoco = mujoco_installed()
    for name, robot in robots.items():
        log(f"{name}: ABA alone and closed-loop steps at 1 kHz, {rounds} interleaved rounds")
        if mujoco:
            log(f"{name}: and the tick with the MuJoCo plant, in the same rounds")
        peers = installed_peers() if name == step_robot and robot.nq == robot.nv else []
        if peers:
            log(f"{name}: and, in the same rounds, the peers' Python loops: {', '.join(peers)}")
        series = tick_series(
            robot, refs[name], peers, rounds=rounds, seconds=seconds, mujoco=mujoco
        )
        details[name] = det = tick_figures(series, robot.nv)
        if peers:
            details["peers"] = peer_figures(series, peers, name)
        if name == step_robot:
            out["aba_us"] = det["aba_us"]
            out["step_rk4_us"] = det["step_rk4_pd_us"]
            out["step_ratio_rk4"] = det["ratio_rk4_pd"]
            out["step_euler_us"] = det["step_euler_pd_us"]

    log(f"{controller_robot}: RBFNN-O (m = 50) controller calls in a closed loop")
    lat = latency_figures(robots[controller_robot], rounds)
    out["controller_p50_us"], out["controller_p99_us"] = lat["p50_us"], lat["p99_us"]
    details["controller"] = lat["details"]

    log(
        f"{step_robot}: Driver.update (RBFNN-O) in a closed loop paced at 1 kHz, default and "
        "SCHED_FIFO (20 s each, each followed by 20 s of a bare spin of its p50)"
    )
    upd = update_figures(robots[step_robot])
    out["update_p50_us"] = upd["default"]["p50_us"]
    out["update_p999_us"] = upd["default"]["p999_us"]
    out["update_fifo_p50_us"] = upd["fifo"]["p50_us"]
    out["update_fifo_p999_us"] = upd["fifo"]["p999_us"]
    out["update_unpaced_fifo_p999_us"] = upd["fifo_unpaced"]["p999_us"]
    out["update_fifo_floor_p999_us"] = upd["fifo"]["floor_p999_us"]
    details["update"] = upd

    log(f"{step_robot}: batched simulation, B = {batch}, against one run at a time")
    bat = batch_figures(
        robots[step_robot], refs[step_robot], rounds=rounds, seconds=seconds, batch=batch
    )
    out[f"batch_speedup_{batch}"] = bat["speedup"]
    details["batch"] = bat["details"]

    if paper:
        from rbfnn.paper import run_paper

        log("the paper experiment, end to end (figures excluded)")
        t0 = time.perf_counter()
        run = run_paper(progress=False)
        out["paper_s"] = time.perf_counter() - t0
        details["paper"] = run.timing
    out["details"] = details
    return out


def format_speed(fig: dict[str, Any]) -> str:
    """A human-readable summary with the ratios."""
    d = fig["details"]
    lines = []
    for name, v in d.items():
        if isinstance(v, dict) and "aba_us" in v:
            lines.append(
                f"{name} (nv = {v['nv']}): ABA {v['aba_us']:.2f} us | 1 kHz RK4 tick: plant "
                f"alone {v['step_rk4_plant_us']:.1f} us = {v['ratio_rk4_plant']:.2f} x 4 ABA, "
                f"with PD {v['step_rk4_pd_us']:.1f} us = {v['ratio_rk4_pd']:.2f} x, with "
                f"RBFNN-O {v['step_rk4_rbfnn_o_us']:.1f} us = {v['ratio_rk4_rbfnn_o']:.2f} x | "
                f"semi-implicit Euler tick: PD {v['step_euler_pd_us']:.1f} us = "
                f"{v['ratio_euler_pd']:.2f} x ABA, RBFNN-O {v['step_euler_rbfnn_o_us']:.1f} us "
                f"= {v['ratio_euler_rbfnn_o']:.2f} x"
            )
            if f"step_{MUJOCO_TICK}_us" in v:
                lines.append(
                    f"{name}: 1 kHz tick with PD on the MuJoCo plant (RK4) "
                    f"{v[f'step_{MUJOCO_TICK}_us']:.1f} us = {v[f'ratio_{MUJOCO_TICK}']:.2f} x the "
                    "Pinocchio plant's"
                )
    c = d["controller"]
    lines.append(
        f"RBFNN-O call ({c['robot']}, m = {c['m']}, {c['calls']} calls in a closed loop, "
        f"medians over {len(c['p99_us_by_round'])} rounds): p50 {fig['controller_p50_us']:.1f} "
        f"us, p99 {fig['controller_p99_us']:.1f} us ({fig['controller_p99_us'] / 10:.1f} % of a "
        f"1 ms period; p99 by round {min(c['p99_us_by_round']):.1f}-"
        f"{max(c['p99_us_by_round']):.1f} us, max {c['max_us']:.0f} us)"
    )
    u = d.get("update")
    if u:

        def shown(case: dict) -> str:
            if case["p50_us"] is None:
                return "not granted"
            floor = case.get("floor_p999_us")
            beside = "" if floor is None else f" (a bare spin of that p50: p99.9 {floor:.1f} us)"
            return f"p50 {case['p50_us']:.1f} us, p99.9 {case['p999_us']:.1f} us{beside}"

        for how, suffix in (("paced at 1 kHz", ""), ("unpaced", "_unpaced")):
            lines.append(
                f"Driver.update ({u['robot']}, RBFNN-O, {u['calls']} calls of a closed loop "
                f"{how}): default scheduling {shown(u['default' + suffix])}; SCHED_FIFO "
                f"{shown(u['fifo' + suffix])}"
            )
    b = d["batch"]
    key = f"batch_speedup_{b['B']}"
    lines.append(
        f"batched, B = {b['B']}: {b['robot_steps_per_s']:,.0f} robot-steps/s against "
        f"{b['sequential_per_s']:,.0f} one at a time = {fig[key]:.1f} x (median of rounds, "
        f"{min(b['speedup_by_round']):.1f}-{max(b['speedup_by_round']):.1f} x)"
    )
    if "paper_s" in fig:
        lines.append(f"paper experiment end to end: {fig['paper_s']:.1f} s")
    for v in d.get("peers", {}).values():
        lines.append(
            f"{v['label']}, PD in Python, {v['robot']}: {v['step_us']:.1f} us per 1 ms step; "
            f"rbfnn's RK4 tick with PD = {v['rbfnn_ratio']:.2f} x that, its four ABA calls "
            f"alone = {v['four_aba_ratio']:.2f} x"
        )
    return "\n".join(lines)
