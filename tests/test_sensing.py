"""Sensing and actuation against references written out by hand: the encoder's staircase, the
low-pass's closed-form step response, seeded noise, the torque-speed envelope."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rbfnn
from rbfnn.engine.actuation import Actuation, ActuatorBank
from rbfnn.engine.sensing import Sensing, SensorBank
from rbfnn.errors import ParameterError

DT = 1e-3


def bank(robot, sensing, q0=None, v0=None):
    q0 = robot.neutral() if q0 is None else q0
    v0 = np.zeros(robot.nv) if v0 is None else v0
    return SensorBank([sensing], robot, DT, q0, v0, batched=False)


def test_the_encoder_on_a_slow_ramp_is_the_exact_staircase(paper_robot):
    counts = 2**12
    res = 2 * np.pi / counts
    b = bank(paper_robot, Sensing(encoder_counts=[counts, 0]))
    ramp = np.linspace(-0.01, 0.02, 3001)  # about 20 counts, 150 samples a count
    b.chunk(len(ramp))
    seen = np.array([b.measure(np.array([x, x]), np.zeros(2), k, k)[0] for k, x in
                     enumerate(ramp)])  # fmt: skip
    stairs = res * np.floor(ramp / res + 0.5)  # the nearest count, written out
    np.testing.assert_array_equal(seen[:, 0], stairs)
    np.testing.assert_array_equal(seen[:, 1], ramp)  # 0 counts: no encoder on joint 2
    assert len(np.unique(seen[:, 0])) == len(np.unique(stairs)) >= 20


def test_the_filtered_difference_of_a_unit_velocity_step_is_the_closed_form(paper_robot):
    fc = 40.0
    b = bank(paper_robot, Sensing(velocity=f"diff:{fc:g}"))
    n = 200
    b.chunk(n)
    t = np.arange(n) * DT
    q = np.where(t[:, None] > 0, t[:, None] - 0.0, 0.0) * np.ones(2)  # v = 1 from t = 0
    v_seen = np.array([b.measure(q[k], np.zeros(2), k, k)[1] for k in range(n)])
    # A first-order low-pass of a unit step applied at the first tick: 1 - exp(-2 pi fc t).
    closed = 1.0 - np.exp(-2 * np.pi * fc * t)
    np.testing.assert_allclose(v_seen[:, 0], closed, rtol=0, atol=1e-9)


def test_noise_is_reproducible_from_its_seed_and_each_signal_has_its_own(paper_robot):
    def draws(seed, **kw):
        b = bank(paper_robot, Sensing(position_noise=1e-3, seed=seed, **kw))
        b.chunk(50)
        return np.array([b.measure(np.zeros(2), np.zeros(2), k, k)[0] for k in range(50)])

    a, again, other = draws(3), draws(3), draws(4)
    np.testing.assert_array_equal(a, again)
    assert not np.allclose(a, other)
    assert 0.7e-3 < a.std() < 1.3e-3
    # A velocity sensor's noise comes from another stream: the positions' draws are unchanged.
    np.testing.assert_array_equal(a, draws(3, velocity="sensor", velocity_noise=0.1))


def test_a_continuous_joint_is_measured_on_its_angle_across_pi():
    robot = rbfnn.robots.load("kinova")
    assert robot.nq > robot.nv
    cont = np.flatnonzero(robot.continuous)[0]
    b = bank(robot, Sensing(encoder_counts=2**10, velocity="diff"))
    b.chunk(3)
    angles = np.zeros(robot.nv)
    seen = []
    for k, a in enumerate((np.pi - 0.001, -np.pi + 0.001, -np.pi + 0.003)):
        angles[cont] = a
        seen.append(b.measure(robot.configuration(angles), np.zeros(robot.nv), k, k))
    res = 2 * np.pi / 2**10
    got = robot.angles(seen[2][0])[cont]
    assert abs(got - res * np.round((-np.pi + 0.003) / res)) < 1e-12
    # The difference goes the short way round: about +0.002 rad in a tick, not -2 pi.
    assert abs(seen[1][1][cont] - res * np.round(0.002 / res) / DT) < 2 * res / DT


@pytest.mark.parametrize("velocity", ["true", "diff", "diff:20"])
def test_an_arm_on_its_reference_shows_no_error_through_the_chain(velocity):
    """The reference through the chain's estimate and delay equals the measurement of an arm
    exactly on it, to rounding (continuous joints across pi included); within half a count
    with an encoder. Without alignment the same arm reads the reference's motion as error."""
    robot = rbfnn.robots.load("kinova")
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, seed=1)
    qd, vd, _ = traj.evaluate(np.arange(600) * DT)
    qd = qd * 2.0  # the continuous joints cross pi
    q_d = [robot.configuration(x) for x in qd]
    seen = []
    for counts in (None, 2**12):
        for align in (True, False):
            sens = Sensing(encoder_counts=counts, velocity=velocity, delay=2, align_reference=align)
            b = bank(robot, sens, q_d[0], vd[0])
            b.chunk(len(qd))
            e, de = [], []
            for k in range(len(qd)):
                qm, vm = b.measure(q_d[k], vd[k], k, k)
                qr, vr = b.reference(q_d[k], vd[k], k)
                e.append(robot.difference(qm, qr))
                de.append(vr - vm)
            seen.append((np.abs(e).max(), np.abs(de).max()))
    (e0, de0), (e_raw, _), (e_enc, _), _ = seen
    assert e0 < 1e-12 and de0 < 1e-9
    assert e_enc <= 0.5 * 2 * np.pi / 2**12 + 1e-12
    assert e_raw > 1e-3  # two ticks of the reference's motion


def test_the_envelope_falls_with_speed_driving_and_holds_the_peak_braking(paper_robot):
    peak = np.array([10.0, 4.0])
    acts = ActuatorBank([Actuation(no_load_speed=[2.0, 1.0])], paper_robot, DT, [peak], False)
    big = np.array([100.0, 100.0])
    np.testing.assert_allclose(acts.envelope(big, np.array([1.0, 0.5])), [5.0, 2.0])
    np.testing.assert_allclose(acts.envelope(-big, np.array([1.0, 0.5])), [-10.0, -4.0])
    np.testing.assert_allclose(acts.envelope(big, np.array([3.0, 0.0])), [-5.0, 4.0])
    np.testing.assert_allclose(acts.envelope(np.array([1.0, -1.0]), np.zeros(2)), [1.0, -1.0])


def test_slew_and_delay_of_the_command(paper_robot):
    acts = ActuatorBank([Actuation(delay=2, slew=[1000.0, 1e9])], paper_robot, DT, [None], False)
    out = [acts.command(np.array([5.0, 5.0]), k) for k in range(8)]
    np.testing.assert_allclose([o[1] for o in out], [0, 0, 5, 5, 5, 5, 5, 5])
    np.testing.assert_allclose([o[0] for o in out], [0, 0, 1, 2, 3, 4, 5, 5])


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(encoder_counts=-4), "'encoder_counts' parameter of Sensing"),
        (dict(velocity="diff:0"), "cutoff of the 'velocity' parameter"),
        (dict(velocity="kalman"), "'velocity' parameter of Sensing must be one of"),
        (dict(velocity_noise=0.1), "needs velocity='sensor'"),
        (dict(delay=1.5), "'delay' parameter of Sensing must be a whole number"),
        (dict(seed=-1), "'seed' parameter of Sensing"),
    ],
)
def test_bad_sensing(kw, match):
    with pytest.raises(ParameterError, match=match):
        Sensing(**kw)


def test_checks_against_the_loop(paper_robot):
    with pytest.raises(ParameterError, match="below the Nyquist rate"):
        Sensing(velocity="diff:600").check(paper_robot, DT, 100)
    with pytest.raises(ParameterError, match="shorter than the run"):
        Sensing(delay=100).check(paper_robot, DT, 100)
    with pytest.raises(ParameterError, match="shorter than the run"):
        Actuation(delay=100).check(paper_robot, DT, 100, None)
    with pytest.raises(ParameterError, match="'slew' parameter of Actuation"):
        Actuation(slew=0)
    assert Sensing().ideal and Actuation().ideal and not Sensing(delay=1).ideal
    assert math.isclose(Sensing(encoder_counts=4).resolution(paper_robot)[0], np.pi / 2)
