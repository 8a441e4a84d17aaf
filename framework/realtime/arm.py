"""A simulated arm on the wall clock, in its own process, behind the packets of :mod:`.protocol`.

It behaves as a real arm's controller box does (libfranka's 1 kHz loop, FRI, RTDE's servo
loop): each tick it sends the measured state, and applies the newest command it received in
time. It does not wait for the controller.

**Start-up.** The arm waits for a HELLO that names it (:func:`~.protocol.arm_identity`) and
gives the reference's start configuration. It then stands there at rest, as brakes hold a real
arm, answers with a WELCOME (its control period and its loop: the delays, counting the link's
tick, and the velocity estimate, so that the controller's default gains are made for them) and
sends HOLDING states. Its clock starts at the first valid command.

**Timing.** State ``k`` goes out at tick ``k``; the command that answers it is applied from tick
``k + 1`` on. That tick is the transport every real link has; it is the loop's command delay,
so a profile's one-tick command delay is this tick, and only a longer one adds ticks in the
arm's actuation chain.

**Faults.** A command not in by its tick is a miss: up to :data:`MAX_MISSES` in a row the arm
applies the last command again (libfranka's reflex comes after about 20 at 1 kHz); past that it
brakes (:func:`brake_torque`: damping, with gravity compensated by its own model, then holding
where it came to rest) and is FAULTED until a RECOVER. A faulted arm also takes a new
controller's HELLO, as after its controller crashed: a new session at the same arm time, still
FAULTED until that controller's RECOVER. A command that is not finite, of another
arm, session or version, of the wrong size, or not newer than the last one taken is refused and
counted, never applied. With no controller (no HELLO within :data:`HELLO_WAIT` s of the start,
or none heard for :data:`EXIT_AFTER` s) the arm exits.

**Clocks.** ``clock="real"`` paces by sleeping on the socket to each tick's deadline (a
spinning loop would starve the controller on a 2-core machine); ``clock="virtual"`` waits for
each command instead, so a test of the state machines does not depend on jitter.

**Its own lateness.** A hardware arm's clock is its own; this arm's is a process that the OS
may not run on time. Where it sends a state more than half a period after that tick's time, its
clock slips to the moment it sends (:data:`SLIP`): the tick still gets a whole period for its
answer, and the states behind it are not sent back to back, which no controller could answer
and which would fault the loop for the arm's own stall. The ticks it slipped and the wall time
they lost are counted (``slips``, ``slipped_s``) and each tick's lag is kept (``send_lag``),
so that a report tells the controller's misses from the arm's own.
"""

from __future__ import annotations

import ipaddress
import math
import secrets
import select
import socket
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from .protocol import (
    BRAKING,
    BYE,
    COMMAND,
    FAULTED,
    HELLO,
    HOLDING,
    MODES,
    RECOVER,
    RUNNING,
    STATE,
    VELOCITIES,
    WELCOME,
    Endpoint,
    Packets,
    Refused,
    arm_identity,
)

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from ..engine import Actuation, Plant, Sensing

__all__ = [
    "MAX_MISSES",
    "EXIT_AFTER",
    "HELLO_WAIT",
    "BRAKE_RATE",
    "REST_SPEED",
    "SimulatedArm",
    "ArmLog",
    "brake_torque",
    "bind_socket",
]

#: The share of a period by which the simulated arm may send a state late before its clock
#: slips to the moment it sends (the module's notes, "Its own lateness").
SLIP = 0.5

#: Misses in a row that the arm bridges by applying the last command again; one more brakes.
MAX_MISSES = 20
#: Seconds an arm goes on without hearing from its controller before it exits.
EXIT_AFTER = 10.0
#: Seconds an arm waits at its start for a controller's HELLO (the controller may spend
#: seconds setting up its nodes first).
HELLO_WAIT = 60.0
#: The braking law's damping rate, 1/s: ``D_i = BRAKE_RATE * M_ii(q)``.
BRAKE_RATE = 20.0
#: Below this speed on every joint (rad/s, m/s) a braking arm holds where it is.
REST_SPEED = 1e-3


def bind_socket(host: str, port: int, *, allow_remote: bool = False) -> socket.socket:
    """A UDP socket bound to ``host:port``.

    Raises
    ------
    rbfnn.errors.ParameterError
        A host that is not a loopback address without ``allow_remote``, a bad address, or a
        port that is taken.
    """
    try:
        ip = ipaddress.ip_address(socket.gethostbyname(host))
    except (OSError, ValueError) as exc:
        raise ParameterError(f"The address {host!r} does not resolve ({exc}).") from None
    if not ip.is_loopback and not allow_remote:
        raise ParameterError(
            f"The address {host} is not a loopback one; the link listens on 127.0.0.1 unless "
            "--allow-remote is given (then on the address given)."
        )
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((str(ip), int(port)))
    except OSError as exc:
        sock.close()
        raise ParameterError(f"Cannot listen on {ip}:{port}: {exc.strerror or exc}.") from None
    return sock


def brake_torque(robot: Robot, q: np.ndarray, v: np.ndarray, hold: np.ndarray | None,
                 limit: np.ndarray | None) -> np.ndarray:  # fmt: skip
    """The braking law: ``g(q) - D v``, then ``g(q) + K (hold - q) - D v`` once at rest.

    ``D_i = BRAKE_RATE * M_ii(q)`` stops each joint's own motion in about ``3 / BRAKE_RATE`` s;
    ``K_i = D_i^2 / (4 M_ii)`` holds the rest position critically damped. Saturated at the
    effort ``limit`` (nv,) where given.

    Parameters
    ----------
    robot : Robot
        The arm's own model.
    q, v : numpy.ndarray, shapes (nq,), (nv,)
        Its true state.
    hold : numpy.ndarray, shape (nq,), or None
        Where it came to rest (None while still braking).
    limit : numpy.ndarray, shape (nv,), or None
    """
    inertia = np.diag(robot.mass_matrix(q))
    D = BRAKE_RATE * inertia
    tau = robot.gravity(q) - D * v
    if hold is not None:
        tau = tau + (D * D / (4.0 * inertia)) * robot.difference(q, hold)
    if limit is not None:
        tau = np.clip(tau, -limit, limit)
    return tau


@dataclass
class ArmLog:
    """What a :class:`SimulatedArm` ran: its true state per tick from its clock's start, and
    its events.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Arm time of each tick, s.
    q, v : numpy.ndarray, shapes (N, nq), (N, nv)
        True state at each tick.
    tau : numpy.ndarray, shape (N, nv)
        Torque the plant received over each tick, N m.
    mode : numpy.ndarray of uint8, shape (N,)
        The mode at each tick (:data:`~.protocol.MODES`).
    seq : numpy.ndarray of int, shape (N,)
        The state packet's sequence number of each tick.
    round_trip : numpy.ndarray, shape (N,)
        From the state's send to its command's arrival, s (NaN where none arrived in time).
    send_lag : numpy.ndarray, shape (N,)
        How late the arm itself sent each tick's state after that tick's time on its clock, s:
        the simulated arm's own scheduling, which a hardware arm's clock does not have. A
        tick the arm sent late leaves its controller less than a period to answer.
    events : list of dict
        Every hold, brake, fault, recovery and refused packet: ``t`` (arm time, s),
        ``wall`` (s since the arm started), ``event`` and ``detail``.
    counters : dict
        ``missed``, ``late``, ``refused`` (by reason), ``ticks``, and ``slips`` and
        ``slipped_s``: the ticks the arm itself sent late enough for its clock to slip
        (:data:`SLIP`), and the wall time they lost, s.
    scheduling : dict
        What the OS granted: ``policy``, ``priority``, ``cpu``.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    mode: np.ndarray
    seq: np.ndarray
    round_trip: np.ndarray
    send_lag: np.ndarray
    events: list[dict[str, Any]] = field(default_factory=list)
    counters: dict[str, Any] = field(default_factory=dict)
    scheduling: dict[str, Any] = field(default_factory=dict)


#: The ``SCHED_FIFO`` priorities of the loop's threads: the arm's tick, the controller's tick,
#: and the controller's helper threads (:meth:`~.driver.Driver.helpers`), which must not
#: preempt its tick but must not wait behind an ordinary process while they hold the
#: interpreter.
ARM_PRIORITY, CONTROL_PRIORITY, HELPER_PRIORITY = 80, 70, 60


def realtime_scheduling(priority: int = ARM_PRIORITY, cpu: int | None = None, *, tid: int = 0,
                        ) -> dict[str, Any]:  # fmt: skip
    """Ask the OS for ``SCHED_FIFO`` at ``priority`` and, given ``cpu``, one core; what was
    granted (a user without the right keeps the default scheduling, and it says so).

    ``tid`` is the thread (its ``native_id``; 0: the calling one). Linux schedules threads,
    not processes: each thread of a real-time process asks for its own policy."""
    import os

    out: dict[str, Any] = {"policy": "default", "priority": 0, "cpu": None}
    if cpu is not None and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(tid, {int(cpu)})
            out["cpu"] = int(cpu)
        except OSError:
            pass
    if hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(int(priority)))
            out["policy"], out["priority"] = "SCHED_FIFO", int(priority)
        except (OSError, PermissionError):
            pass
    return out


class TickRecords:
    """The arm's per-tick records, kept in blocks of :attr:`BLOCK` ticks that are never copied
    while it runs.

    Growing one array by doubling copies megabytes within a single tick (at 65,536 ticks, 65.5 s
    at 1 kHz): the arm itself then misses its deadlines, and the burst of states it sends to
    catch up faults the loop.

    Parameters
    ----------
    nq, nv : int
        The configuration's and the velocity's sizes.
    """

    #: Ticks per block (16 s at 1 kHz); a new block is allocated zeroed, which the OS does
    #: lazily, in microseconds.
    BLOCK = 1 << 14

    def __init__(self, nq: int, nv: int) -> None:
        self._shapes = {"t": ((), float), "q": ((nq,), float), "v": ((nv,), float),
                        "tau": ((nv,), float), "mode": ((), np.uint8), "seq": ((), np.int64),
                        "round_trip": ((), float), "send_lag": ((), float)}  # fmt: skip
        self._blocks: list[dict[str, np.ndarray]] = []
        self.n = 0

    def add(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, mode: int, seq: int,
            send_lag: float) -> None:  # fmt: skip
        """One stepped tick (its round trip NaN until :meth:`set_round_trip`)."""
        i = self.n % self.BLOCK
        if i == 0:
            self._blocks.append({k: np.zeros((self.BLOCK, *shape), dtype=dtype)
                                 for k, (shape, dtype) in self._shapes.items()})  # fmt: skip
        b = self._blocks[-1]
        b["t"][i], b["q"][i], b["v"][i], b["tau"][i] = t, q, v, tau
        b["mode"][i], b["seq"][i], b["send_lag"][i] = mode, seq, send_lag
        b["round_trip"][i] = math.nan
        self.n += 1

    def set_round_trip(self, rt: float) -> None:
        """The round trip of the last tick added, s."""
        self._blocks[-1]["round_trip"][(self.n - 1) % self.BLOCK] = rt

    def columns(self) -> list[np.ndarray]:
        """Every record, in :class:`ArmLog`'s order (``t, q, v, tau, mode, seq, round_trip,
        send_lag``)."""
        return [self.column(k) for k in self._shapes]

    def column(self, key: str) -> np.ndarray:
        """One record over every tick added, (N, ...)."""
        shape, dtype = self._shapes[key]
        if not self._blocks:
            return np.zeros((0, *shape), dtype=dtype)
        return np.concatenate([b[key] for b in self._blocks])[: self.n]


class SimulatedArm:
    """The plant, stepped at the control rate on the wall clock (or in lockstep), behind a
    UDP socket (see the module notes).

    Parameters
    ----------
    robot : Robot
        The arm as declared: its identity, limits and braking model.
    plant : Plant
        Its truth (an actuation's armature is added to it, as in any run).
    dt : float
        Control period, s.
    sock : socket.socket
        Bound (:func:`bind_socket`).
    sensing, actuation : optional
        The loop's chains, as :func:`rbfnn.simulate` takes them. The actuation's delay counts
        the link's own tick: a delay of 1 adds none.
    substeps, integrator
        The plant's integration over a tick, as :func:`rbfnn.simulate` takes them.
    clock : {"real", "virtual"}
    duration : float, optional
        Seconds of arm time to run; None: until the controller leaves or Ctrl-C.
    max_misses : int
    exit_after : float
        s.
    torque_limit : optional
        As :func:`rbfnn.simulate` takes it (default the URDF's effort limits).
    """

    def __init__(
        self,
        robot: Robot,
        plant: Plant,
        dt: float,
        sock: socket.socket,
        *,
        sensing: Sensing | None = None,
        actuation: Actuation | None = None,
        substeps: int = 1,
        integrator: str = "rk4",
        clock: str = "real",
        duration: float | None = None,
        max_misses: int = MAX_MISSES,
        exit_after: float = EXIT_AFTER,
        torque_limit: Any = None,
    ) -> None:
        from ..engine.actuation import Actuation
        from ..engine.plant import torque_limits

        if clock not in ("real", "virtual"):
            raise ParameterError(
                f"The 'clock' parameter of SimulatedArm must be 'real' or 'virtual'. Got "
                f"{clock!r} instead."
            )
        self.robot, self.dt, self.sock = robot, float(dt), sock
        self.clock, self.duration = clock, duration
        self.max_misses, self.exit_after = int(max_misses), float(exit_after)
        self.sensing = sensing
        self.identity = arm_identity(robot)
        self.packets = Packets(robot.nq, robot.nv)
        self.endpoint = Endpoint(self.packets, self.identity)
        arm_delay = 0 if actuation is None else max(0, actuation.delay - 1)
        self.link_delay = 1 + arm_delay  # the loop's command delay, in ticks
        if actuation is not None:
            rotor = actuation.rotor_inertia(robot)
            if np.any(rotor > 0):
                plant = plant.with_armature(rotor)
            actuation = Actuation(delay=arm_delay, slew=actuation.slew, armature=0.0,
                                  no_load_speed=actuation.no_load_speed)  # fmt: skip
        self.plant, self.actuation = plant, actuation
        self.limit = torque_limits(plant.robot, torque_limit, "rbfnn arm")
        self.substeps, self.integrator = int(substeps), integrator
        self._late = 0  # answers that came after their tick

    @property
    def address(self) -> tuple[str, int]:
        """Where it listens: ``(host, port)``."""
        host, port = self.sock.getsockname()[:2]
        return host, port

    def welcome_fields(self) -> dict[str, Any]:
        """The WELCOME's payload: the loop the controller's gains must be made for."""
        s = self.sensing
        velocity = "true" if s is None else s.source
        return {
            "dt": self.dt,
            "command_delay": self.link_delay,
            "sensor_delay": 0 if s is None else s.delay,
            "velocity": VELOCITIES.index(velocity),
            "cutoff": 0.0 if s is None or s.cutoff is None else float(s.cutoff),
            "max_misses": self.max_misses,
            "exit_after": self.exit_after,
        }

    # ------------------------------------------------------------------------------------
    def serve(self, *, progress: Any = None) -> ArmLog:
        """Wait for a controller, then run until the duration, the controller's leaving or
        Ctrl-C; the log of what it ran.

        Parameters
        ----------
        progress : callable, optional
            ``progress(t)`` now and then, with the arm time in s.
        """
        from ..engine.actuation import ActuatorBank
        from ..engine.plant import plant_step
        from ..engine.sensing import SensorBank

        robot, dt, pk, ep = self.robot, self.dt, self.packets, self.endpoint
        sock = self.sock
        wall0 = time.perf_counter()
        events: list[dict[str, Any]] = []
        t_arm = 0.0

        def event(name: str, detail: str = "") -> None:
            # "monotonic": the system's clock, the same in every process of the machine.
            events.append({"t": t_arm, "wall": time.perf_counter() - wall0,
                           "monotonic": time.monotonic(), "event": name,
                           "detail": detail})  # fmt: skip

        # --- start-up: a HELLO naming this arm
        peer, q0 = self._handshake(event)
        session = ep.session
        q = robot.configuration(np.asarray(q0, dtype=float)[None])[0]
        v = np.zeros(robot.nv)
        sock.sendto(pk.pack(WELCOME, self.identity, session, 0, 0.0, **self.welcome_fields()),
                    peer)  # fmt: skip
        event("hello", f"start at {np.round(np.asarray(q0), 4).tolist()}")
        sense = None if self.sensing is None else SensorBank([self.sensing], robot, dt, q, v,
                                                             False)  # fmt: skip
        act = None
        if self.actuation is not None and self.actuation.shapes_torque:
            act = ActuatorBank([self.actuation], robot, dt, [self.limit], False)
        advance = plant_step([self.plant], False).hold(self.integrator, dt, self.substeps, q, v)
        lim = self.limit

        rec = TickRecords(robot.nq, robot.nv)

        mode = HOLDING
        last_cmd = np.zeros(robot.nv)  # what was applied, for a miss
        hold_at: np.ndarray | None = None
        misses = missed = 0
        slips, slipped = 0, 0.0  # ticks the arm itself sent late, and the time they lost
        k_run = 0  # ticks of arm time
        seq = 0
        chunk_left = 0
        # The command that answered the state before, received in its tick's window: it goes
        # over this tick (the link's one tick of transport).
        pending: np.ndarray | None = None
        bye = recover = False
        last_heard = time.perf_counter()
        next_tick = time.perf_counter()
        stop_reason = "duration"
        state_rec = pk.record(STATE)
        state_rec["arm"] = self.identity
        state_rec["session"] = session
        try:
            while True:
                now = time.perf_counter()
                if pending is not None or bye or recover:
                    last_heard = now
                if bye:
                    stop_reason = "the controller left"
                    event("bye")
                    break
                if recover and mode == FAULTED:
                    # The brakes hold it at rest until the first command.
                    mode, misses, v = HOLDING, 0, np.zeros(robot.nv)
                    event("recover", "back to holding")
                    pending = None
                # Until its first command the controller may still be setting up (its gains
                # wait for the WELCOME's loop): the start-up's patience, not exit_after.
                patience = self.exit_after if k_run or mode != HOLDING else HELLO_WAIT
                if now - last_heard > patience:
                    stop_reason = f"no controller for {patience:g} s"
                    event("exit", stop_reason)
                    break
                # --- this tick's mode and command, from what answered the state before
                if mode == HOLDING and pending is not None:
                    mode = RUNNING
                    event("run", "the first valid command: the clock starts")
                if mode == RUNNING:
                    if self.duration is not None and t_arm >= self.duration - 1e-9:
                        break
                    if pending is not None:
                        last_cmd, misses = pending, 0
                    else:
                        misses += 1
                        missed += 1
                        if misses > self.max_misses:
                            mode, hold_at = BRAKING, None
                            event("brake", f"{misses} commands missed in a row")
                        elif misses == 1:
                            event("hold", "a command missed: the last one again")
                if mode == BRAKING and np.all(np.abs(v) < REST_SPEED):
                    mode, hold_at = FAULTED, q.copy()
                    event("fault", "at rest, holding; a recovery request clears it")
                # --- send state `seq` at this tick
                if sense is not None and mode != HOLDING:
                    if chunk_left == 0:
                        sense.chunk(1024)
                        chunk_left = 1024
                    qs, vs = sense.measure(q, v, k_run, 1024 - chunk_left)
                    chunk_left -= 1
                else:
                    qs, vs = q, v
                state_rec["seq"] = seq
                state_rec["t"] = t_arm
                state_rec["mode"] = mode
                state_rec["misses"] = misses
                state_rec["missed"] = missed
                state_rec["late"] = self._late
                state_rec["refused"] = ep.refused_total
                state_rec["q"] = qs
                state_rec["v"] = vs
                sent_at = time.perf_counter()
                sock.sendto(state_rec.tobytes(), peer)
                # next_tick: this tick's time on the arm's clock (none in lockstep)
                send_lag = math.nan if self.clock == "virtual" else sent_at - next_tick
                if send_lag > SLIP * dt:
                    # The arm's own process ran late: its clock slips, and the answer to this
                    # state has a whole period from now.
                    next_tick = sent_at
                    slips += 1
                    slipped += send_lag
                # --- the plant over this tick, before the wait: its next state is ready to go
                stepped = mode != HOLDING  # the brakes hold it: no time passes for the arm
                if stepped:
                    if mode in (BRAKING, FAULTED):
                        tau = brake_torque(self.plant.robot, q, v, hold_at, lim)
                    else:
                        tau = last_cmd
                        if act is not None:
                            tau = act.command(tau, k_run)
                        if lim is not None:
                            tau = np.minimum(np.maximum(tau, -lim), lim)
                        if act is not None:
                            tau = act.envelope(tau, v)
                    rec.add(t_arm, q, v, tau, mode, seq, send_lag)
                    q, v = advance(q, v, tau)
                # --- wait for the answer to this state until the next tick's deadline
                next_tick += dt
                pending, rt, bye, recover, hello = self._wait(
                    seq, sent_at, next_tick, event, faulted=mode == FAULTED
                )
                if hello is not None:
                    # A controller reattaching to the faulted arm: a new session, the same
                    # arm time; the arm stays faulted until it asks to recover.
                    peer, last_heard = hello, time.perf_counter()
                    ep.session = secrets.randbits(31) + 1
                    session = ep.session
                    state_rec["session"] = session
                    sock.sendto(pk.pack(WELCOME, self.identity, session, 0, 0.0,
                                        **self.welcome_fields()), peer)  # fmt: skip
                    event("reattach", "a new controller said hello; faulted until it recovers")
                if stepped:
                    rec.set_round_trip(rt)
                    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                        stop_reason = "the plant diverged"
                        event("diverged")
                        break
                    k_run += 1
                    t_arm = k_run * dt
                    if progress is not None and k_run % 1000 == 0:
                        progress(t_arm)
                seq += 1
        except KeyboardInterrupt:
            stop_reason = "interrupted"
            event("interrupted")
        counters = {"ticks": rec.n, "missed": missed, "late": self._late,
                    "slips": slips, "slipped_s": slipped,
                    "refused": dict(ep.refused), "stop": stop_reason}  # fmt: skip
        return ArmLog(*rec.columns(), events, counters)

    # ------------------------------------------------------------------------------------

    def _handshake(self, event) -> tuple[Any, np.ndarray]:
        """Wait for a HELLO naming this arm (at most :data:`HELLO_WAIT` s); its sender and
        start."""
        ep, sock = self.endpoint, self.sock
        end = time.perf_counter() + HELLO_WAIT
        while True:
            left = end - time.perf_counter()
            if left <= 0:
                raise ParameterError(
                    f"rbfnn arm: no controller said hello within {HELLO_WAIT:g} s."
                )
            sock.settimeout(left)
            try:
                data, peer = sock.recvfrom(65536)
            except TimeoutError:
                continue
            try:
                rec = ep.check(data, (HELLO,), newer=False)
            except Refused as exc:
                event("refused", f"{exc} (waiting for a hello)")
                continue
            ep.session = secrets.randbits(31) + 1
            sock.setblocking(False)  # the tick loop waits by select()
            return peer, np.array(rec["q0"], dtype=float)

    def _wait(self, seq: int, sent_at: float, deadline: float, event, *, faulted: bool = False):
        """Receive until ``deadline`` (real clock) or the answer to state ``seq`` (virtual).

        A faulted arm also takes a new controller's HELLO (a controller that reattaches after
        the last one was lost).

        Returns ``(command or None, round trip s or NaN, bye, recover, hello)``, ``hello`` the
        new controller's address or None."""
        sock, ep = self.sock, self.endpoint
        command, rt, bye, recover, hello = None, math.nan, False, False, None
        virtual = self.clock == "virtual"
        give_up = time.perf_counter() + self.exit_after
        while True:
            now = time.perf_counter()
            if virtual:
                if command is not None or bye or recover or hello is not None:
                    return command, rt, bye, recover, hello
                left = give_up - now
                if left <= 0:
                    return command, rt, bye, recover, hello
            else:
                left = deadline - now
                if left <= 0:
                    return command, rt, bye, recover, hello
            # select() waits to the microsecond; a socket timeout rounds up to the millisecond,
            # which would overshoot every deadline by up to a tick.
            if not select.select((sock,), (), (), left)[0]:
                continue
            try:
                data, peer = sock.recvfrom(65536)
            except BlockingIOError:
                continue
            arrived = time.perf_counter()
            if faulted and self._is_hello(data):
                try:
                    ep.check(data, (HELLO,), newer=False)
                except Refused as exc:
                    event("refused", f"{exc} (a hello)")
                    continue
                hello = peer
                continue
            try:
                rec = ep.check(data, (COMMAND, RECOVER, BYE), newer=True)
            except Refused as exc:
                event("refused", str(exc))
                continue
            kind = int(rec["kind"])
            if kind == BYE:
                bye = True
            elif kind == RECOVER:
                recover = True
            elif int(rec["seq"]) == seq:
                command = np.array(rec["tau"], dtype=float)
                rt = arrived - sent_at
            else:  # the answer to an earlier state, after its tick: never applied
                self._late += 1

    def _is_hello(self, data: bytes) -> bool:
        """Whether ``data`` is a packet of the HELLO kind (checked whole afterwards)."""
        try:
            return int(self.packets.unpack(data)["kind"]) == HELLO
        except Refused:
            return False


def mode_name(mode: int) -> str:
    """The name of a mode code."""
    return MODES.get(int(mode), str(mode))
