"""The controller's end of the link: keep the arm's pace, one command per state.

:class:`ArmLink` speaks :mod:`.protocol` to an arm (``rbfnn arm``, or a real arm's bridge that
speaks it). :func:`run_control` is the loop: receive the state, run the controller at the arm's
time (:class:`~.driver.Driver`), send the command. While the arm is not running (holding before
its clock starts, braking or faulted), the controller neither learns nor advances.
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from .protocol import (
    BYE,
    COMMAND,
    FAULTED,
    HELLO,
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

    from ..sampled_loop import LoopLag
    from .driver import Driver

__all__ = ["ArmLink", "Welcome", "ControlLog", "run_control", "parse_address"]


def parse_address(text: str, owner: str = "--arm", *, any_port: bool = False) -> tuple[str, int]:
    """``HOST:PORT`` as ``(host, port)``; with ``any_port``, port 0 (any free one) too.

    Raises
    ------
    rbfnn.errors.ParameterError
        Not ``HOST:PORT`` with a port in 1..65535 (0..65535 with ``any_port``).
    """
    host, sep, port = str(text).rpartition(":")
    low = 0 if any_port else 1
    if not sep or not host or not port.isdigit() or not low <= int(port) < 65536:
        raise ParameterError(
            f"{owner} must be HOST:PORT with a port in {low}..65535 (e.g. 127.0.0.1:7000). "
            f"Got {text!r} instead."
        )
    return host, int(port)


@dataclass(frozen=True)
class Welcome:
    """What the arm said in its WELCOME.

    Attributes
    ----------
    dt : float
        Its control period, s.
    lag : LoopLag
        Its loop: the command delay (with the link's tick), the sensor delay and the velocity.
    max_misses : int
    exit_after : float
        s.
    session : int
    """

    dt: float
    lag: LoopLag
    max_misses: int
    exit_after: float
    session: int


class ArmLink:
    """A controller's socket to one arm.

    Parameters
    ----------
    robot : Robot
        The arm the controller was made for: its identity must be the arm's.
    address : (str, int)
        The arm's ``HOST:PORT``.
    timeout : float
        s to wait for the arm's answer to HELLO.
    """

    def __init__(self, robot: Robot, address: tuple[str, int], *, timeout: float = 5.0) -> None:
        self.robot, self.address, self.timeout = robot, address, float(timeout)
        self.identity = arm_identity(robot)
        self.packets = Packets(robot.nq, robot.nv)
        self.endpoint = Endpoint(self.packets, self.identity)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(address)
        # Non-blocking, waited on by poll(): a tick then costs one poll and the reads, where a
        # socket timeout costs a mode switch per call.
        self.sock.setblocking(False)
        self._poll = select.poll()
        self._poll.register(self.sock, select.POLLIN)
        self._cmd = self.packets.record(COMMAND)
        self._cmd["arm"] = self.identity
        #: States read past because a newer one had already arrived.
        self.skipped = 0

    def hello(self, q0: np.ndarray) -> Welcome:
        """Name the arm, give the start configuration ``q0`` (nq,); the arm's WELCOME.

        Raises
        ------
        rbfnn.errors.ParameterError
            No answer within ``timeout`` (no arm there, or an arm of another identity, which
            refuses the HELLO).
        """
        from ..sampled_loop import LoopLag

        pk = self.packets
        self.sock.send(pk.pack(HELLO, self.identity, 0, 0, 0.0, q0=np.asarray(q0, dtype=float)))
        end = time.perf_counter() + self.timeout
        while True:
            left = end - time.perf_counter()
            if left <= 0:
                raise ParameterError(
                    f"No arm answered at {self.address[0]}:{self.address[1]} within "
                    f"{self.timeout:g} s (none listening, one of another arm than "
                    f"{self.robot.name}, or one that runs another controller: an arm takes "
                    "a new controller only while it is faulted)."
                )
            rec = self.receive(left, kinds=(WELCOME,), newer=False)
            if rec is None:
                continue
            self.endpoint.session = int(rec["session"])
            self._cmd["session"] = self.endpoint.session
            cutoff = float(rec["cutoff"])
            lag = LoopLag(
                sensor_delay=int(rec["sensor_delay"]),
                command_delay=int(rec["command_delay"]),
                velocity=VELOCITIES[int(rec["velocity"])],
                cutoff=cutoff if cutoff > 0 else None,
            )
            return Welcome(float(rec["dt"]), lag, int(rec["max_misses"]),
                           float(rec["exit_after"]), self.endpoint.session)  # fmt: skip

    def receive(self, timeout: float, *, kinds=(STATE,), newer: bool = True):
        """The newest packet of ``kinds`` that passes the checks, or None at ``timeout`` s (a
        refused packet is counted in ``endpoint.refused`` and skipped).

        Packets that queued up while the controller was busy are read through to the last:
        answering an older state would make every answer after it late by as many ticks (a
        standing queue that a loop answering one state per state never drains).
        """
        end = time.perf_counter() + timeout
        # The handshake takes the first packet that passes: what follows the WELCOME is the
        # tick's to read.
        through = kinds == (STATE,)
        while True:
            left = end - time.perf_counter()
            if left <= 0:
                return None
            if self._poll.poll(math.ceil(left * 1e3)):
                rec = self._read(kinds, newer, through)
                if rec is not None:
                    return rec

    def _read(self, kinds, newer: bool, through: bool):
        """The first packet waiting that passes the checks, or (``through``) the newest: None
        where none waiting passes. Each one read past counts in :attr:`skipped`."""
        sock, check = self.sock, self.endpoint.check
        rec = None
        while True:
            try:
                data = sock.recv(65536)
            except (BlockingIOError, ConnectionRefusedError):
                return rec
            try:
                taken = check(data, kinds, newer=newer)
            except Refused:
                continue
            if rec is not None:
                self.skipped += 1
            rec = taken
            if not through:
                return rec

    def command(self, seq: int, t: float, tau: np.ndarray) -> None:
        """Send the torque ``tau`` (nv,) that answers state ``seq`` (at arm time ``t``)."""
        rec = self._cmd
        rec["seq"] = seq
        rec["t"] = t
        rec["tau"] = tau
        self.sock.send(rec.tobytes())

    def recover(self, seq: int) -> None:
        """Ask a faulted arm to hold again (Franka's error recovery)."""
        self.sock.send(self.packets.pack(RECOVER, self.identity, self.endpoint.session, seq, 0.0))

    def bye(self, seq: int) -> None:
        """Tell the arm this controller leaves."""
        try:
            self.sock.send(self.packets.pack(BYE, self.identity, self.endpoint.session, seq, 0.0))
        except OSError:
            pass

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


@dataclass
class ControlLog:
    """What the controller saw and did, one row per state it answered while the arm ran.

    Attributes
    ----------
    seq : numpy.ndarray of int, shape (N,)
        The state's sequence number (the arm's tick).
    t : numpy.ndarray, shape (N,)
        The reference's time, s: the arm's time less the driver's run-in.
    q_meas, v_meas : numpy.ndarray, shapes (N, nq), (N, nv)
    q_des, v_des : numpy.ndarray, shapes (N, nq), (N, nv)
    tau_fb, tau_ff : numpy.ndarray, shape (N, nv)
        N m.
    compute : numpy.ndarray, shape (N,)
        The controller's own time per tick, s.
    events : list of dict
        Faults seen, recoveries asked: ``t``, ``wall``, ``event``, ``detail``.
    counters : dict
        ``states``, ``refused`` (by reason), ``late_chunks``, ``stop``.
    """

    seq: np.ndarray
    t: np.ndarray
    q_meas: np.ndarray
    v_meas: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    tau_fb: np.ndarray
    tau_ff: np.ndarray
    compute: np.ndarray
    events: list[dict[str, Any]] = field(default_factory=list)
    counters: dict[str, Any] = field(default_factory=dict)


def run_control(
    link: ArmLink,
    driver: Driver,
    duration: float,
    *,
    recover: bool = False,
    live: Any = None,
) -> ControlLog:
    """Answer the arm's states until ``duration`` s of arm time, or the arm stops talking.

    Parameters
    ----------
    link : ArmLink
        After :meth:`ArmLink.hello`.
    driver : Driver
        Set up with the arm's ``dt`` and lag.
    duration : float
        s of arm time after the driver's run-in (which is not recorded).
    recover : bool
        Ask a faulted arm to recover (else the run ends at a fault).
    live : callable, optional
        ``live(t, row)`` every 100 ticks, ``row`` the last 100 ticks' rate and latencies.
    """
    robot = link.robot
    nq, nv = robot.nq, robot.nv
    cap = int(math.ceil(duration / driver.dt)) + 16
    SEQ = np.zeros(cap, dtype=np.int64)
    T = np.zeros(cap)
    QM, VM, QD = np.zeros((cap, nq)), np.zeros((cap, nv)), np.zeros((cap, nq))
    VD, FB, FF = np.zeros((cap, nv)), np.zeros((cap, nv)), np.zeros((cap, nv))
    CT = np.zeros(cap)
    n = 0
    events: list[dict[str, Any]] = []
    wall0 = time.perf_counter()
    stop = "duration"
    faulted = False
    wait = max(1.0, 50 * driver.dt)
    run_in = driver.run_in_ticks * driver.dt
    origin: float | None = None
    try:
        while True:
            rec = link.receive(wait)
            if rec is None:
                stop = f"no state from the arm for {wait:g} s"
                break
            seq, t, mode = int(rec["seq"]), float(rec["t"]), int(rec["mode"])
            # This controller's clock starts at the arm's time of the first state it sees: 0
            # on a new arm, the time it faulted at on one this controller reattached to.
            if origin is None:
                origin = t
            t -= origin
            q, v = rec["q"], rec["v"]
            if mode == FAULTED or (mode != RUNNING and faulted):
                if not faulted:
                    faulted = True
                    events.append({"t": t, "wall": time.perf_counter() - wall0,
                                   "event": "fault", "detail": "the arm is faulted: learning "
                                   "stopped"})  # fmt: skip
                if mode == FAULTED and recover:
                    link.recover(seq)
                    events.append(
                        {
                            "t": t,
                            "wall": time.perf_counter() - wall0,
                            "event": "recover",
                            "detail": "recovery requested",
                        }
                    )
                    faulted = False
                elif mode == FAULTED:
                    stop = "the arm faulted"
                    break
                continue
            running = mode == RUNNING
            # The reference's own time: the run-in's ticks come before its zero.
            t_ref = t - run_in
            if running and t_ref >= duration - 1e-9:
                break  # the ticks of [0, duration), as rbfnn run has them
            t0 = time.perf_counter()
            fb, ff = driver.terms(t, q, v, learn=running)
            link.command(seq, t, fb + ff)
            dt_c = time.perf_counter() - t0
            if running and t_ref > -0.5 * driver.dt:
                if n == cap:
                    break
                qd, vd = driver.last_
                SEQ[n], T[n], QM[n], VM[n], QD[n], VD[n] = seq, t_ref, q, v, qd, vd
                FB[n], FF[n], CT[n] = fb, ff, dt_c
                n += 1
                if live is not None and n % 100 == 0:
                    live(t, SEQ[max(0, n - 100) : n], CT[max(0, n - 100) : n])
    except KeyboardInterrupt:
        stop = "interrupted"
    finally:
        link.bye(int(SEQ[n - 1]) + 1 if n else 0)
    counters = {"states": n, "refused": dict(link.endpoint.refused), "skipped": link.skipped,
                "late_chunks": driver.late_chunks, "stop": stop}  # fmt: skip
    return ControlLog(SEQ[:n].copy(), T[:n].copy(), QM[:n].copy(), VM[:n].copy(),
                      QD[:n].copy(), VD[:n].copy(), FB[:n].copy(), FF[:n].copy(),
                      CT[:n].copy(), events, counters)  # fmt: skip
