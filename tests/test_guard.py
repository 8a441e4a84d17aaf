"""The learning guard: learning that cannot run away on an arm heavier than its model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rbfnn.controllers.guard import LearningGuard
from rbfnn.defaults import GUARD_RATE_STEPS, GUARD_STEP, learning_corner_floor


class _Learner:
    """What the guard touches of a controller: its state, corner and rate factor."""

    def __init__(self, nv: int) -> None:
        self.lam_ = np.full(nv, 8.0)
        self.learn_scale_ = np.ones(nv)
        self.guarded_ = False
        self.w = np.zeros(nv)
        self.restored: list[tuple[float, list[int]]] = []

    def state(self):
        return {"w": self.w.copy()}

    def restore_learning(self, state, joints):
        self.w[joints] = state["w"][joints]
        self.restored.append((float(state["w"][joints[0]]), list(joints)))


def _feed(guard, ctrl, levels, n=100):
    """Periods of ``n`` ticks whose error peaks at ``levels[p]`` (nv,), the learned state ``w``
    counting the periods; the events."""
    events = []
    for p, level in enumerate(levels):
        e = np.outer(np.sin(np.linspace(0, 2 * np.pi, n, endpoint=False)), level)
        # The state period p leaves, kept by the tick loop at the next period's first tick,
        # before the chunk's errors reach the guard.
        ctrl.w[:] = p + 1
        guard.keep(ctrl.state())
        events += guard.observe(e, p * n)
    return events


def test_the_guard_acts_on_a_rise_and_climbs_its_ladder():
    ctrl = _Learner(2)
    floor = np.array([0.5, 0.5])
    guard = LearningGuard(ctrl, 100, 1e-3, floor, ["a", "b"])
    assert guard.due == 100
    # Joint b learns (falls), joint a falls then rises again and again.
    a = [1.0, 0.5, 0.4, 0.3, 0.3, 2.0, 0.3, 0.3, 2.0, 0.3, 0.3, 2.0, 0.3, 0.3, 2.0]
    a += [0.3, 0.3, 2.0, 0.3, 0.3, 2.0]
    b = np.geomspace(1.0, 1e-3, len(a))
    events = _feed(guard, ctrl, np.c_[a, b])
    assert [ev.joint for ev in events] == ["a"] * len(events)
    actions = [ev.action for ev in events]
    assert actions == ["corner"] + ["rate"] * GUARD_RATE_STEPS + ["stop"]
    assert events[0].corner == pytest.approx(floor[0])  # to the floor at once
    assert ctrl.learn_scale_[0] == 0.0 and ctrl.learn_scale_[1] == 1.0
    assert ctrl.lam_[1] == 8.0 and ctrl.guarded_
    assert events[1].scale == pytest.approx(1 / GUARD_STEP)
    assert events[0].best == pytest.approx(0.3, rel=0.05)
    # Each action restores the state the best period started from (period 3, whose state
    # counted 3); the last one then stops the joint's learning there.
    assert [r[0] for r in ctrl.restored] == [3.0] * len(events)
    assert "restored its best period's learning" in events[0].describe()


def test_a_runaway_within_a_period_gets_the_guard_at_its_next_look():
    """3 s periods, a look every second: a jump to 30 times the best period, 1.2 s into
    period 2, is acted on at the look at 2 s into it; a rise to 5 times waits for the
    period's end (the rise rule); in the next period both are held, as after any action."""
    ctrl = _Learner(2)
    n = 3000
    guard = LearningGuard(ctrl, n, 1e-3, np.array([0.5, 0.5]), ["a", "b"])
    wave = np.sin(np.linspace(0, 6 * np.pi, n, endpoint=False))
    events = []
    for p in range(4):
        e = 1e-3 * np.c_[wave, wave]
        if p == 2:
            e[1200:, 0] *= 30.0
            e[1200:, 1] *= 5.0
        if p == 3:  # the transient back to the restored learning
            e[:, 0] *= 30.0
        ctrl.w[:] = p + 1
        guard.keep(ctrl.state())
        for lo in range(0, n, 500):  # blocks that do not end at the looks
            events += guard.observe(e[lo : lo + 500], p * n + lo)
    a, b = [ev for ev in events if ev.joint == "a"], [ev for ev in events if ev.joint == "b"]
    assert len(a) == 1 and a[0].runaway and a[0].t == pytest.approx(8.0)
    assert a[0].action == "corner" and a[0].period == 2
    assert a[0].mate == pytest.approx(0.03, rel=0.01)
    assert "within period 3" in a[0].describe()
    assert len(b) == 1 and not b[0].runaway and b[0].t == pytest.approx(9.0)
    assert ctrl.restored[0] == (1.0, [0])  # the state the best period (1) started from


def test_the_guard_leaves_learning_noise_and_the_first_period_alone():
    ctrl = _Learner(1)
    guard = LearningGuard(ctrl, 100, 1e-3, np.array([0.5]), ["a"])
    rng = np.random.default_rng(0)
    events = []
    # A first period far below the rest (the start at zero error), then a floor whose
    # measurement is a quantized signal: rises of a few counts are no rise.
    for p in range(30):
        guard.keep(ctrl.state())
        level = 1e-3 if p == 0 else 0.5
        e = level * np.sin(np.linspace(0, 2 * np.pi, 100, endpoint=False))
        if p > 5:  # converged to a few counts of 1e-4 rad
            e = np.round(rng.normal(0, 1.5e-4, 100) / 1e-4) * 1e-4
        events += guard.observe(e[:, None], p * 100)
    assert events == []
    assert len(guard.by_period_) == 30


def test_the_floor_is_the_corner_for_a_hundred_times_the_inertia():
    from rbfnn.defaults import peak_inertia
    from rbfnn.robots import load
    from rbfnn.trajectories import FourierTrajectory

    ur5 = load("ur5")
    traj = FourierTrajectory.random(ur5, seed=0)
    K2 = np.linspace(1.0, 6.0, ur5.nv)
    floor = learning_corner_floor(ur5, traj, K2)
    peak = peak_inertia(ur5, traj)
    np.testing.assert_allclose(floor * 100 * peak, K2)
    # With lambda at the floor, the learning error answers the learned torque in phase at
    # every frequency on a joint of 100 times the peak inertia: Re G(iw) > 0.
    K1, I = 10.0, 100 * peak[0]
    w = np.geomspace(1e-2, 1e3, 400)
    lam = floor[0]
    G = (1j * w + lam) / (I * (1j * w) ** 2 + K2[0] * 1j * w + K2[0] * K1)
    assert (G.real > 0).all()
    G = (1j * w + K1) / (I * (1j * w) ** 2 + K2[0] * 1j * w + K2[0] * K1)
    assert (G.real < 0).any()  # the paper's e2 (lambda = K1) does not


def test_without_the_guard_the_unknown_rotor_spins_the_wrist():
    """Kinova's wrist with 0.1 kg m^2 of rotor the model lacks (130 times its inertia): the
    plain law pumps the error up to pi within 30 s. With the guard, the first period's
    measured response shows the rotor, and the gains retuned to it track."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.metrics import mate_by_period

    last = {}
    for guard in (False, True):
        config = ExperimentConfig(robot="kinova", controller="rbfnn-o", duration=60.0,
                                  armature=0.1, params={"guard": guard})  # fmt: skip
        exp = build(config)
        res = exp.run(on_divergence="return")
        by = np.array(mate_by_period(res.t, res.e, exp.trajectory.period))
        last[guard] = by[-1].max()
        if guard:
            events = res.meta["guard"]["events"]
            assert {ev["action"] for ev in events} == {"retune"}
            wrist = next(ev for ev in events if ev["joint"] == "j2s6s200_joint_6")
            assert wrist["armature"] == pytest.approx(0.1, rel=0.05)  # the plant's rotor
            assert wrist["t"] < 2 * exp.trajectory.period  # after the first period
        else:
            assert "guard" not in res.meta
    assert last[False] > 3.0  # at pi: the wrist turns away from its reference
    assert last[True] < 1e-3  # PD on this loop: 0.58 rad


def test_a_payload_is_no_rotor_to_the_guard():
    """Kinova with 1 kg at its tool and no rotor: held at the URDF's links, the response shows
    3.2 kg m^2 on the elbow (the payload's coupling), and gains retuned to that diverge on the
    true arm at 3.3 s. The guard's check fits the tool body too: what it retunes to on a joint
    is at most what the payload truly adds to that joint's peak inertia along the reference
    (CRBA of the arm with the payload), and the run goes on."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.robots import with_payload

    config = ExperimentConfig(robot="kinova", controller="rbfnn-o", duration=5.0, payload=1.0,
                              viscous=0.5)  # fmt: skip
    exp = build(config)
    res = exp.run(on_divergence="return")
    assert res.status == "success"
    robot, traj = exp.robot, exp.trajectory
    heavy = with_payload(robot, 1.0)
    q, _, _ = traj.evaluate(np.linspace(0, traj.period, 400, endpoint=False))
    X = robot.configuration(q)

    def peak(arm):
        d = arm.model.createData()
        return np.max([np.diag(pin.crba(arm.model, d, x)) for x in X], axis=0)

    added = peak(heavy) - peak(robot)
    for ev in res.meta["guard"]["events"]:
        if ev["action"] == "retune":
            assert ev["armature"] <= 1.5 * added[ev["index"]] + 1e-3, (ev, added)


def test_on_the_model_the_guard_never_acts():
    """The arm is its model: the response shows no rotor and the error never rises."""
    import rbfnn

    robot = rbfnn.robots.load("ur5")
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, seed=0)
    res = rbfnn.simulate(robot, "rbfnn-o", traj, 3.2 * traj.period)
    assert res.meta["guard"]["events"] == []
    assert res.meta["controller"]["guard"] is True


def test_on_the_wall_clock_the_guard_acts_as_in_the_simulation():
    """The Driver's guard (its own thread, fed from the tick's records) on a loop stepped in
    lockstep: the events and errors of the simulation of the same run."""
    from rbfnn.engine.checks import initial_state
    from rbfnn.engine.plant import plant_step
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.realtime.driver import Driver

    cfg = ExperimentConfig(robot="asr_twodof", controller="rbfnn-o", duration=1.5, armature=0.1)
    res = build(cfg).run(on_divergence="return")
    sim = [(ev["t"], ev["joint"], ev["action"]) for ev in res.meta["guard"]["events"]]
    assert [a for _, _, a in sim] == ["retune", "retune"]  # the rotor, found at t = 1 s

    exp = build(cfg)
    dt, robot = cfg.control_dt, exp.robot
    plant = exp.plant.with_armature(exp.actuation.rotor_inertia(robot))
    q, v = initial_state(robot, exp.trajectory, None, None)
    advance = plant_step([plant], False).hold("rk4", dt, 1, q, v)
    n = len(res.t)
    err = np.zeros((n, robot.nv))
    with Driver(robot, exp.controller, exp.trajectory, dt, guard_block=0.1) as drv:
        for k in range(n):
            fb, ff = drv.terms(k * dt, q, v)
            err[k] = robot.difference(q, drv.last_[0])
            q, v = advance(q, v, fb + ff)
            if (k + 1) % drv.watch.block == 0:
                drv.watch.drain()
    wall = [(ev["t"], ev["joint"], ev["action"]) for ev in drv.watch.summary()["events"]]
    assert wall == sim
    arm = [ev["armature"] for ev in drv.watch.summary()["events"]]
    np.testing.assert_allclose(arm, 0.1, rtol=1e-2)
    np.testing.assert_allclose(err, res.e, atol=1e-9)


def test_on_the_wall_clock_the_guard_bridges_missed_states_and_no_braked_gap():
    """States the loop read through (30 % of the ticks) leave the rotor found as before; a gap
    of more ticks than the arm bridges leaves no fit across it."""
    from rbfnn.engine.checks import initial_state
    from rbfnn.engine.plant import plant_step
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.realtime.driver import Driver

    cfg = ExperimentConfig(robot="asr_twodof", controller="rbfnn-o", duration=1.5, armature=0.1)
    found = {}
    for case in ("dropped", "braked"):
        exp = build(cfg)
        dt, robot = cfg.control_dt, exp.robot
        plant = exp.plant.with_armature(exp.actuation.rotor_inertia(robot))
        q, v = initial_state(robot, exp.trajectory, None, None)
        advance = plant_step([plant], False).hold("rk4", dt, 1, q, v)
        rng = np.random.default_rng(0)
        tau = np.zeros(robot.nv)
        with Driver(robot, exp.controller, exp.trajectory, dt, max_misses=20) as drv:
            for k in range(1500):
                seen = rng.random() >= 0.3 if case == "dropped" else not 500 <= k < 530
                if k == 0 or seen:
                    fb, ff = drv.terms(k * dt, q, v)
                    tau = fb + ff
                q, v = advance(q, v, tau)
                if (k + 1) % drv.watch.block == 0:
                    drv.watch.drain()
        found[case] = drv.watch.summary()["events"]
    assert [(ev["t"], ev["action"]) for ev in found["dropped"]] == [(1.0, "retune")] * 2
    np.testing.assert_allclose([ev["armature"] for ev in found["dropped"]], 0.1, rtol=0.02)
    assert found["braked"] == []
