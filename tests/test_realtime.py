"""The arm and its controller on the wall clock: packets, the arm's state machine, the loop."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest

from rbfnn.errors import ParameterError
from rbfnn.experiment import ExperimentConfig, build_plant, build_robot
from rbfnn.realtime.arm import (
    MAX_MISSES,
    SimulatedArm,
    TickRecords,
    bind_socket,
    brake_torque,
)
from rbfnn.realtime.control import ArmLink, parse_address
from rbfnn.realtime.protocol import (
    BRAKING,
    COMMAND,
    FAULTED,
    HOLDING,
    RUNNING,
    STATE,
    VERSION,
    Endpoint,
    Packets,
    Refused,
    arm_identity,
)


@pytest.fixture(scope="module")
def paper():
    cfg = ExperimentConfig(robot="paper_2dof", controller="pd", duration=1.0)
    robot = build_robot(cfg)
    return cfg, robot


def test_packets_go_and_come_back_and_bad_ones_are_refused(paper):
    _, robot = paper
    ident = arm_identity(robot)
    pk = Packets(robot.nq, robot.nv)
    ep = Endpoint(pk, ident, session=7)
    good = pk.pack(COMMAND, ident, 7, 5, 0.005, tau=[1.0, -2.0])
    rec = ep.check(good, (COMMAND,))
    assert rec["seq"] == 5 and list(rec["tau"]) == [1.0, -2.0]
    assert ep.last_seq == 5
    bad = {
        "stale": pk.pack(COMMAND, ident, 7, 5, 0.005, tau=[0.0, 0.0]),
        "arm": pk.pack(COMMAND, ident ^ 1, 7, 6, 0.006, tau=[0.0, 0.0]),
        "session": pk.pack(COMMAND, ident, 8, 6, 0.006, tau=[0.0, 0.0]),
        "size": good[:-1],
        "nonfinite": pk.pack(COMMAND, ident, 7, 6, 0.006, tau=[np.nan, 0.0]),
    }
    wrong_version = bytearray(pk.pack(COMMAND, ident, 7, 6, 0.006, tau=[0.0, 0.0]))
    wrong_version[4:6] = (VERSION + 1).to_bytes(2, "little")
    bad["version"] = bytes(wrong_version)
    inf = pk.pack(COMMAND, ident, 7, 6, 0.006, tau=[0.0, np.inf])
    for reason, data in bad.items():
        with pytest.raises(Refused) as info:
            ep.check(data, (COMMAND,))
        assert info.value.reason == reason
    with pytest.raises(Refused, match="nonfinite"):
        ep.check(inf, (COMMAND,))
    # A state where a command is expected is of the wrong kind for that end.
    state = pk.pack(STATE, ident, 7, 9, 0.0, mode=RUNNING, q=[0, 0], v=[0, 0])
    with pytest.raises(Refused, match="kind"):
        ep.check(state, (COMMAND,))
    assert ep.refused == {"stale": 1, "arm": 1, "session": 1, "size": 1, "nonfinite": 2,
                          "version": 1, "kind": 1}  # fmt: skip
    assert ep.last_seq == 5  # nothing refused moved it


def test_a_number_that_is_not_finite_is_refused_wherever_it_sits(paper):
    """In the header's time, in the first and the last float field of a state, and a magic
    that is not rbfnn's: each refused by its reason, the field named."""
    _, robot = paper
    ident = arm_identity(robot)
    pk = Packets(robot.nq, robot.nv)
    assert pk.float_spans[STATE] == [(pk.dtypes[STATE].fields["q"][1], robot.nq + robot.nv)]
    ep = Endpoint(pk, ident, session=3)
    cases = {
        "t": pk.pack(STATE, ident, 3, 1, np.nan, mode=RUNNING, q=[0, 0], v=[0, 0]),
        "q": pk.pack(STATE, ident, 3, 2, 0.0, mode=RUNNING, q=[np.inf, 0], v=[0, 0]),
        "v": pk.pack(STATE, ident, 3, 3, 0.0, mode=RUNNING, q=[0, 0], v=[0, -np.inf]),
    }
    for name, data in cases.items():
        with pytest.raises(Refused, match=f"nonfinite: {name}$"):
            ep.check(data, (STATE,))
    other = bytearray(pk.pack(STATE, ident, 3, 4, 0.0, mode=RUNNING, q=[0, 0], v=[0, 0]))
    other[:4] = b"XXXX"
    with pytest.raises(Refused, match="magic"):
        ep.check(bytes(other), (STATE,))
    assert ep.refused == {"nonfinite": 3, "magic": 1} and ep.last_seq == -1
    rec = ep.check(pk.pack(STATE, ident, 3, 5, 0.005, mode=RUNNING, q=[1, 2], v=[3, 4]), (STATE,))
    assert list(rec["q"]) == [1, 2] and list(rec["v"]) == [3, 4] and rec["t"] == 0.005


def test_a_drivers_helper_threads_take_their_own_priority(paper_robot, paper_traj):
    """``realtime_scheduling(tid=...)`` sets one thread's policy, not its caller's (Linux
    schedules threads): the driver's helpers can run below the tick's priority."""
    import os

    from rbfnn.controllers import RBFNN
    from rbfnn.realtime.arm import HELPER_PRIORITY, realtime_scheduling
    from rbfnn.realtime.driver import Driver

    with Driver(paper_robot, RBFNN(centers="kmeans", m=10), paper_traj, 1e-3) as driver:
        helpers = driver.helpers()
        assert helpers and all(th.is_alive() for th in helpers)
        before = os.sched_getscheduler(0)
        got = realtime_scheduling(priority=HELPER_PRIORITY, tid=helpers[0].native_id)
        if got["policy"] == "default":
            pytest.skip("the OS grants no SCHED_FIFO here")
        assert os.sched_getscheduler(helpers[0].native_id) == os.SCHED_FIFO
        assert os.sched_getparam(helpers[0].native_id).sched_priority == HELPER_PRIORITY
        assert os.sched_getscheduler(0) == before  # the caller's own policy is unchanged


def test_the_arms_records_keep_every_tick_across_their_blocks():
    """The records grow by blocks, never by copying within a tick: every value added comes
    back in order past a block's end, with each tick's own round trip."""
    rec = TickRecords(3, 2)
    n = TickRecords.BLOCK + 5
    for k in range(n):
        rec.add(k * 1e-3, np.full(3, k), np.full(2, -k), np.full(2, 2 * k), k % 4, k, 1e-6 * k)
        if k % 3:
            rec.set_round_trip(1e-4 * k)
    assert len(rec._blocks) == 2
    k = np.arange(n)
    np.testing.assert_array_equal(rec.column("seq"), k)
    np.testing.assert_array_equal(rec.column("q")[:, 1], k)
    np.testing.assert_array_equal(rec.column("tau")[:, 0], 2 * k)
    np.testing.assert_array_equal(rec.column("mode"), k % 4)
    rt = rec.column("round_trip")
    np.testing.assert_array_equal(np.isnan(rt), k % 3 == 0)
    np.testing.assert_allclose(rt[k % 3 > 0], 1e-4 * k[k % 3 > 0])
    assert rec.column("send_lag")[-1] == pytest.approx(1e-6 * (n - 1))
    assert TickRecords(1, 1).column("q").shape == (0, 1)


def test_an_arm_of_other_limits_has_another_identity(paper):
    _, robot = paper
    other = build_robot(ExperimentConfig(robot="chain2", controller="pd"))
    assert arm_identity(robot) != arm_identity(other)
    assert arm_identity(robot) == arm_identity(
        build_robot(ExperimentConfig(robot="paper_2dof", controller="pd"))
    )


def test_addresses_and_ports_are_one_line_errors():
    assert parse_address("127.0.0.1:7000") == ("127.0.0.1", 7000)
    with pytest.raises(ParameterError, match="HOST:PORT"):
        parse_address("localhost")
    with pytest.raises(ParameterError, match="not a loopback"):
        bind_socket("8.8.8.8", 0)
    s = bind_socket("127.0.0.1", 0)
    try:
        with pytest.raises(ParameterError, match=r"Cannot listen on 127\.0\.0\.1"):
            bind_socket("127.0.0.1", s.getsockname()[1])
    finally:
        s.close()


class _Arm:
    """A virtual-clock arm on its own thread, and a raw socket to it."""

    def __init__(self, cfg, robot, duration=0.05):
        self.sock = bind_socket("127.0.0.1", 0)
        plant = build_plant(cfg, robot)
        self.arm = SimulatedArm(robot, plant, cfg.control_dt, self.sock, clock="virtual",
                                duration=duration, exit_after=2.0)  # fmt: skip
        self.log = None
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        self.log = self.arm.serve()

    def join(self):
        self.thread.join(timeout=10.0)
        self.sock.close()
        return self.log


def test_the_arm_applies_no_bad_packet_and_counts_each(paper):
    cfg, robot = paper
    arm = _Arm(cfg, robot)
    link = ArmLink(robot, arm.arm.address)
    welcome = link.hello(np.array([0.0, 1.0]))
    assert welcome.lag.command_delay == 1 and welcome.max_misses == MAX_MISSES
    pk, ident, session = link.packets, link.identity, welcome.session
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.connect(arm.arm.address)
    rec = link.receive(2.0)
    assert int(rec["mode"]) == HOLDING
    hold = brake_torque(robot, robot.configuration(np.array([[0.0, 1.0]]))[0], np.zeros(2),
                        None, None)  # fmt: skip
    seen, applied = [], []
    while rec is not None:
        seq = int(rec["seq"])
        seen.append(int(rec["mode"]))
        # Before each good command: one of every bad kind, all for this very tick.
        wrong = bytearray(pk.pack(COMMAND, ident, session, seq, 0.0, tau=[99.0, 99.0]))
        wrong[4:6] = (VERSION + 1).to_bytes(2, "little")
        raw.send(bytes(wrong))
        raw.send(pk.pack(COMMAND, ident, session, seq, 0.0, tau=[99.0, 99.0])[:-8])
        raw.send(pk.pack(COMMAND, ident ^ 5, session, seq, 0.0, tau=[99.0, 99.0]))
        raw.send(pk.pack(COMMAND, ident, session, seq, 0.0, tau=[np.nan, 99.0]))
        raw.send(pk.pack(COMMAND, ident, session, seq, 0.0, tau=[np.inf, 99.0]))
        if seq > 1:
            raw.send(pk.pack(COMMAND, ident, session, seq - 2, 0.0, tau=[99.0, 99.0]))
        link.command(seq, float(rec["t"]), hold)
        applied.append(hold)
        rec = link.receive(1.0)
    link.bye(10**6)
    log = arm.join()
    raw.close()
    assert seen[0] == HOLDING and RUNNING in seen
    n = len(log.t)
    assert n == 50
    # Every tick applied the good command: the same holding torque throughout.
    np.testing.assert_allclose(log.tau, np.broadcast_to(hold, log.tau.shape))
    refused = log.counters["refused"]
    assert refused["version"] >= n and refused["size"] >= n and refused["arm"] >= n
    assert refused["nonfinite"] >= 2 * n and refused["stale"] >= n - 2
    assert log.counters["missed"] == 0


def _arm_in_a_thread(cfg, robot, duration: float):
    """A real-clock arm of ``duration`` s serving in a thread, and a link to it: ``(socket,
    thread, out, link)``, the arm's log in ``out["log"]`` once the thread ends."""
    sock = bind_socket("127.0.0.1", 0)
    arm = SimulatedArm(robot, build_plant(cfg, robot), cfg.control_dt, sock, clock="real",
                       duration=duration, exit_after=3.0)  # fmt: skip
    out = {}
    th = threading.Thread(target=lambda: out.setdefault("log", arm.serve()), daemon=True)
    th.start()
    return sock, th, out, ArmLink(robot, arm.address)


def test_an_arm_that_runs_late_itself_slips_its_clock_and_does_not_fault(paper, monkeypatch):
    """The arm's own process stalls for 40 ms (its plant step sleeps once): its clock slips,
    so that its controller gets a whole period for each state after the stall, and the loop
    goes on without the 40 back-to-back states that would brake it (MAX_MISSES is 20)."""
    import time

    import rbfnn.engine.plant as plant_module

    real = plant_module.plant_step

    class Stalling:
        def __init__(self, step):
            self.step = step

        def hold(self, *args):
            advance = self.step.hold(*args)
            calls = [0]

            def stalled(q, v, tau):
                calls[0] += 1
                if calls[0] == 300:
                    time.sleep(0.040)
                return advance(q, v, tau)

            return stalled

    monkeypatch.setattr(plant_module, "plant_step", lambda *a, **k: Stalling(real(*a, **k)))
    cfg, robot = paper
    sock, th, out, link = _arm_in_a_thread(cfg, robot, 0.6)
    q0 = np.array([0.0, 1.0])
    link.hello(q0)
    q0 = robot.configuration(q0[None])[0]
    braked = False
    while (rec := link.receive(1.0)) is not None:
        if int(rec["mode"]) in (BRAKING, FAULTED):  # the stall faulted the loop: done
            braked = True
            link.bye(int(rec["seq"]) + 1)
            break
        link.command(int(rec["seq"]), float(rec["t"]),
                     brake_torque(robot, rec["q"], rec["v"], q0, None))  # fmt: skip
    th.join(timeout=10.0)
    sock.close()
    assert not braked
    log = out["log"]
    assert log.counters["slips"] >= 1 and log.counters["slipped_s"] >= 0.035
    assert np.nanmax(log.send_lag) >= 0.035


def test_missed_commands_are_bridged_then_the_arm_brakes_and_stays_faulted(paper):
    cfg, robot = paper
    sock, th, out, link = _arm_in_a_thread(cfg, robot, 1.5)
    link.hello(np.array([0.0, 1.0]))
    # Answer 100 states with a push on the first joint, then fall silent: the arm re-applies
    # the last command MAX_MISSES times, brakes, comes to rest and is faulted.
    q0 = robot.configuration(np.array([[0.0, 1.0]]))[0]
    answered = 0
    modes = []
    while True:
        rec = link.receive(1.0)
        if rec is None:
            break
        modes.append(int(rec["mode"]))
        if answered < 100:
            push = brake_torque(robot, rec["q"], rec["v"], q0, None) + [5.0, 0.0]
            link.command(int(rec["seq"]), float(rec["t"]), push)
            answered += int(int(rec["mode"]) == RUNNING)
    th.join(timeout=10.0)
    sock.close()
    log = out["log"]
    names = [e["event"] for e in log.events]
    assert "brake" in names and "fault" in names
    brake = next(e for e in log.events if e["event"] == "brake")
    assert f"{MAX_MISSES + 1} commands missed" in brake["detail"]
    assert BRAKING in modes and FAULTED in modes
    # Moving when it braked; at rest, within its limits, within a second.
    k = int(np.searchsorted(log.t, brake["t"]))
    assert np.max(np.abs(log.v[k])) > 0.05
    assert np.all(np.abs(log.v[k + 1000 :]) < 1e-3)
    lo, hi = robot.angle_limits()
    x = robot.angles(log.q)
    assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)


def test_the_whole_loop_in_lockstep_is_the_simulation_with_a_tick_of_delay(tmp_path):
    """``rbfnn control --clock virtual`` spawns ``rbfnn arm``; with the arm waiting for each
    command, the merged run is the simulation from rest with one tick of command delay: apart
    from the first tick's torque (the answer to the holding state there, none in the
    simulation), the same law on the same plant, and far from a run with none or two."""
    import rbfnn
    from rbfnn import Result
    from rbfnn.experiment import build

    out = tmp_path / "ctl"
    cmd = [sys.executable, "-m", "rbfnn.cli", "control", "--robot", "paper_2dof",
           "--controller", "rbfnn-o", "--duration", "1", "--clock", "virtual", "--quiet",
           "--out", str(out)]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr
    assert "100.000 % answered in time" in done.stdout
    timing = json.loads((out / "timing.json").read_text())
    assert timing["ticks"] == 1000 and timing["missed"] == 0
    wall = Result.load(out / "result.npz")
    assert len(wall.t) == 1000 and np.all(wall.v[0] == 0.0)
    gap = {}
    for delay in (0, 1, 2):
        ex = build(ExperimentConfig(robot="paper_2dof", controller="rbfnn-o", duration=1.0))
        sim = rbfnn.simulate(ex.robot, ex.controller, ex.trajectory, 1.0, control_dt=1e-3,
                             plant=ex.plant, actuation=rbfnn.Actuation(delay=delay),
                             q0=wall.q[0], v0=np.zeros(2))  # fmt: skip
        gap[delay] = float(np.abs(wall.q - sim.q)[200:].max())
        if delay == 1:
            mate = max(sim.metrics()["MATE"])
    assert gap[1] < 2e-4 and gap[1] < gap[0] / 2 and gap[1] < gap[2] / 2, gap
    assert max(wall.metrics()["MATE"]) == pytest.approx(mate, rel=0.02)


def _start_arm(tmp_path, *extra):
    """``rbfnn arm`` on a free port, started here; the process and its address."""
    cmd = [sys.executable, "-m", "rbfnn.cli", "arm", "--robot", "paper_2dof", "--listen",
           "127.0.0.1:0", "--duration", "20", "--exit-after", "1.5", "--quiet",
           "--out", str(tmp_path / "arm"), *extra]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert line.startswith("rbfnn arm: listening on "), proc.stderr.read()
    return proc, line.rsplit(" ", 1)[1].strip()


def _start_control(tmp_path, address, *extra):
    cmd = [sys.executable, "-m", "rbfnn.cli", "control", "--robot", "paper_2dof",
           "--controller", "rbfnn-o", "--duration", "20", "--arm", address, "--quiet",
           "--out", str(tmp_path / "ctl"), *extra]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_running(arm_dir_proc, ctl, seconds):
    import time

    time.sleep(seconds)
    assert ctl.poll() is None, ctl.stderr.read()


def _stop(*procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


def test_a_killed_controller_leaves_the_arm_braked_within_its_limits(tmp_path, paper):
    """SIGKILL at 1.5 s: the arm bridges 20 misses, brakes, is at rest within a second and
    within its limits, then exits on its own; the checkpoints stay readable."""
    import signal
    import time

    from rbfnn.realtime.checkpoint import load_checkpoint
    from rbfnn.realtime.session import load_arm_log

    _, robot = paper
    arm, address = _start_arm(tmp_path)
    ctl = _start_control(tmp_path, address, "--trajectory", "fourier", "--period", "1", "--recover")
    try:
        _wait_running(arm, ctl, 8.0)
        killed = time.monotonic()
        ctl.send_signal(signal.SIGKILL)
        ctl.wait(timeout=10)
        arm.wait(timeout=30)  # it exits once no controller was heard for 1.5 s
    finally:
        _stop(ctl, arm)
    log = load_arm_log(tmp_path / "arm")
    names = [e["event"] for e in log.events]
    assert "brake" in names and "fault" in names, log.events[-5:]
    # The kill's brake (a stall of the machine before it may have braked the arm and been
    # recovered from, with --recover).
    brake = next(e for e in log.events if e["event"] == "brake" and e["monotonic"] >= killed)
    assert f"{MAX_MISSES + 1} commands missed" in brake["detail"]
    k = int(np.searchsorted(log.t, brake["t"]))
    assert np.all(np.abs(log.v[k + 1000 :]) < 1e-2 * np.where(np.isfinite(
        robot.velocity_limit), robot.velocity_limit, 1.0))  # fmt: skip
    lo, hi = robot.angle_limits()
    x = robot.angles(log.q)
    assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
    ckpt = load_checkpoint(tmp_path / "ctl" / "checkpoints")  # periods of 1 s were done
    assert ckpt.period >= 1 and "weights" in ckpt.state


def test_a_stalled_controller_is_bridged_then_braked_and_recovered(tmp_path):
    """SIGSTOP for 10 ms: misses re-apply the last command, no brake. For 0.3 s: the arm brakes
    and is faulted; after SIGCONT the controller sees it, stops learning, and its recovery
    request brings the arm back to holding, then running."""
    import signal
    import time

    from rbfnn.realtime.session import load_arm_log

    arm, address = _start_arm(tmp_path)
    ctl = _start_control(tmp_path, address, "--recover")
    try:
        _wait_running(arm, ctl, 4.0)
        for _ in range(3):
            # The test's own sleep can overshoot on a busy machine: a stall that came out
            # longer than 15 ms is no 10 ms stall, and is made again (the arm, braked by it,
            # is recovered meanwhile).
            short = time.monotonic()
            ctl.send_signal(signal.SIGSTOP)
            time.sleep(0.01)
            ctl.send_signal(signal.SIGCONT)
            stalled = time.monotonic() - short
            time.sleep(1.0 if stalled <= 0.015 else 3.0)
            if stalled <= 0.015:
                break
        assert stalled <= 0.015, f"no stall of 10 ms could be made ({stalled * 1e3:.1f} ms)"
        long = time.monotonic()
        ctl.send_signal(signal.SIGSTOP)
        time.sleep(0.3)
        ctl.send_signal(signal.SIGCONT)
        time.sleep(2.0)
        ctl.send_signal(signal.SIGINT)  # ends the controller's run; the arm then exits
        ctl.wait(timeout=20)
        arm.wait(timeout=30)
    finally:
        _stop(ctl, arm)
    log = load_arm_log(tmp_path / "arm")

    def within(name, t0, t1):
        return [e for e in log.events if e["event"] == name and t0 <= e["monotonic"] <= t1]

    assert within("hold", short, short + 0.1)  # the 10 ms stall: misses bridged...
    assert not within("brake", short, short + 0.1)  # ... and no brake
    assert within("brake", long, long + 0.35) and within("fault", long, long + 1.0)
    assert within("recover", long, long + 2.0) and within("run", long, long + 2.0)
    doc = json.loads((tmp_path / "ctl" / "run.json").read_text())
    seen = [e["event"] for e in doc["events"]]
    assert "fault" in seen and "recover" in seen


def test_the_run_in_starts_at_rest_where_the_arm_stands_and_ends_on_the_reference():
    """UR5's default reference at a phase, from a configuration 0.2 rad off: the run-in starts
    there at rest with no acceleration, its velocity and acceleration are the derivatives of its
    positions (second-order differences), and one tick past its end it is the reference at the
    phase, with the reference's velocity and acceleration."""
    from rbfnn.experiment import build
    from rbfnn.realtime.run_in import run_in

    ex = build(ExperimentConfig(robot="ur5", controller="pd"))
    robot, traj, dt = ex.nominal, ex.trajectory, 1e-3
    phase = 0.37 * traj.period
    q0 = robot.configuration(traj.evaluate([phase - 1.0])[0])[0] + 0.2
    ri = run_in(robot, traj, phase, dt, q_start=q0)
    np.testing.assert_allclose(ri.q[0], q0, atol=1e-12)
    assert np.all(ri.v[0] == 0.0) and np.allclose(ri.a[0], 0.0, atol=1e-12)
    dq = (ri.q[2:] - ri.q[:-2]) / (2 * dt)
    np.testing.assert_allclose(dq, ri.v[1:-1], atol=1e-5)
    dv = (ri.v[2:] - ri.v[:-2]) / (2 * dt)
    np.testing.assert_allclose(dv, ri.a[1:-1], atol=1e-4)
    q_end, v_end, _ = traj.evaluate([phase])
    # One tick past the last: the reference proper.
    assert ri.phase[-1] == pytest.approx(phase - dt, abs=1e-9)
    np.testing.assert_allclose(ri.q[-1] + dt * ri.v[-1], q_end[0], atol=1e-5)
    np.testing.assert_allclose(ri.v[-1] + dt * ri.a[-1], v_end[0], atol=1e-4)
    # Its speed stays within the reference's peak plus the offset's crossing at most at that
    # peak (the rule of its length).
    _, v, _ = traj.evaluate(np.linspace(0, traj.period, 512, endpoint=False))
    peak = np.abs(v).max(axis=0)
    delta = np.abs(q0 - robot.configuration(traj.evaluate(ri.phase[:1])[0])[0])
    assert np.all(15 / 8 * delta / ri.duration <= peak + 1e-9)
    assert np.all(np.abs(ri.v).max(axis=0) <= 2 * peak + 1e-9)


def test_resume_in_lockstep_goes_on_from_the_checkpoint(tmp_path):
    """``rbfnn control --resume`` on a spawned arm (lockstep): after the run-in, the first full
    period is within 2 times the last checkpointed period's MATE, and below the first period of
    the run that learned it (what starting over would give)."""
    base = [sys.executable, "-m", "rbfnn.cli", "control", "--robot", "paper_2dof",
            "--controller", "rbfnn-o", "--clock", "virtual", "--quiet", "--trajectory",
            "fourier", "--period", "1"]  # fmt: skip
    first = subprocess.run([*base, "--duration", "4", "--out", str(tmp_path / "a")],
                           capture_output=True, text=True, timeout=240)  # fmt: skip
    assert first.returncode == 0, first.stderr
    before = json.loads((tmp_path / "a" / "metrics.json").read_text())["MATE_by_period"]
    again = subprocess.run([*base, "--duration", "2", "--resume",
                            str(tmp_path / "a" / "checkpoints"), "--out", str(tmp_path / "b")],
                           capture_output=True, text=True, timeout=240)  # fmt: skip
    assert again.returncode == 0, again.stderr
    after = json.loads((tmp_path / "b" / "metrics.json").read_text())["MATE_by_period"]
    worst = [max(p) for p in before], [max(p) for p in after]
    assert len(worst[0]) == 4 and len(worst[1]) == 2
    assert worst[1][0] <= 2.0 * worst[0][-1], worst
    assert worst[1][0] < 0.75 * worst[0][0], worst  # starting over would be near the first


def test_a_controller_reattaches_to_the_arm_its_crash_left_braked(tmp_path):
    """SIGKILL, then ``rbfnn control --arm HOST:PORT --resume``: the faulted arm takes the new
    controller's hello, recovers at its request, and runs again from where it came to rest."""
    import signal
    import time

    from rbfnn.realtime.session import load_arm_log

    arm, address = _start_arm(tmp_path, "--exit-after", "20")
    ctl = _start_control(tmp_path, address, "--trajectory", "fourier", "--period", "1")
    try:
        _wait_running(arm, ctl, 7.0)
        ctl.send_signal(signal.SIGKILL)
        ctl.wait(timeout=10)
        time.sleep(1.0)  # braked and at rest
        cmd = [sys.executable, "-m", "rbfnn.cli", "control", "--robot", "paper_2dof",
               "--controller", "rbfnn-o", "--duration", "1", "--arm", address, "--quiet",
               "--trajectory", "fourier", "--period", "1", "--resume",
               str(tmp_path / "ctl" / "checkpoints"), "--out", str(tmp_path / "ctl2")]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        arm.wait(timeout=30)  # the new controller's bye ends it
    finally:
        _stop(ctl, arm)
    log = load_arm_log(tmp_path / "arm")
    names = [e["event"] for e in log.events]
    i = names.index("reattach")
    assert "fault" in names[:i] and names[i + 1 : i + 3] == ["recover", "run"], names
    doc = json.loads((tmp_path / "ctl2" / "run.json").read_text())
    assert [e["event"] for e in doc["events"]][:2] == ["fault", "recover"]
    t_run = next(e["t"] for e in log.events[i:] if e["event"] == "run")
    assert log.t[-1] - t_run >= 1.0  # the run-in, then a second of the reference


def test_rbfnn_arm_stops_on_ctrl_c_also_started_with_it_ignored(tmp_path):
    """A shell's background job starts with SIGINT ignored; ``rbfnn arm`` runs until Ctrl-C,
    so it takes SIGINT back: waiting for a controller, it stops at once, in one line."""
    out = tmp_path / "arm"
    argv = [sys.executable, "-m", "rbfnn.cli", "arm", "--robot", "paper_2dof", "--listen",
            "127.0.0.1:0", "--quiet", "--out", str(out)]  # fmt: skip
    # `trap "" INT` then exec: the arm starts with SIGINT ignored, as a background job does.
    proc = subprocess.Popen(
        ["sh", "-c", 'trap "" INT; exec "$@"', "sh", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        assert line.startswith("rbfnn arm: listening on "), line + proc.stderr.read()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 130 and err.strip() == "rbfnn: interrupted", err
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def test_the_timing_report_carries_the_hosts_steal():
    """``steal_seconds`` reads /proc/stat (None elsewhere) and never goes back; the report
    gives the steal of the run and its share of the machine's CPU time."""
    from rbfnn.realtime.control import ControlLog
    from rbfnn.realtime.session import steal_seconds, timing_report

    a = steal_seconds()
    if a is None:
        pytest.skip("no /proc/stat here")
    assert a >= 0.0 and steal_seconds() >= a
    z = np.zeros((0, 2))
    log = ControlLog(np.zeros(0, dtype=np.int64), np.zeros(0), z, z, z, z, z, z, np.zeros(0),
                     counters={"stop": "duration",
                               "host_steal": {"s": 0.5, "wall_s": 10.0, "cpus": 2}})  # fmt: skip
    assert timing_report(log, None)["host_steal"] == {"s": 0.5, "share": 0.025}


def test_the_link_check_reports_the_share_in_time_and_the_hosts_steal(tmp_path):
    """``rbfnn control --check``: 10 s of exchanges with a spawned arm, no controller; its
    report names the ticks, the share answered in time and, where the OS says, the steal."""
    from rbfnn.realtime.session import steal_seconds

    cmd = [sys.executable, "-m", "rbfnn.cli", "control", "--robot", "paper_2dof", "--check",
           "--out", str(tmp_path)]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "rbfnn control --check: 10000 ticks" in done.stdout
    assert "% answered in time" in done.stdout and "p99.9" in done.stdout
    assert ("the machine's host took" in done.stdout) == (steal_seconds() is not None)
    assert (tmp_path / "arm" / "link.npz").exists()
