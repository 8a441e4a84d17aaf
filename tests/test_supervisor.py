"""The supervisor: its bounds by rule, a reference that would trip it, and a runaway stopped."""

from __future__ import annotations

import numpy as np
import pytest

import rbfnn
from rbfnn.controllers import PDController, Supervisor
from rbfnn.controllers.supervisor import supervisor_bounds
from rbfnn.errors import ParameterError
from rbfnn.robots import load
from rbfnn.trajectories import Sinusoid
from rbfnn.trajectories.sampling import sample_period

DT = 1e-3


class Runaway(PDController):
    """PD plus a feedforward torque on the first joint that grows without bound (N m)."""

    name = "runaway"
    learns = False

    def reset(self):
        self.k_ = 0

    def step(self, e, de, q, v, feat):
        fb, _ = super().step(e, de, q, v, feat)
        self.k_ += 1
        ff = np.zeros_like(fb)
        ff[0] = 2000.0 * (self.k_ * self.dt_) ** 2
        return fb, ff


@pytest.fixture(scope="module")
def ur5():
    robot = load("ur5")
    omega = 1.0
    traj = Sinusoid(amplitude=np.full(6, 0.3), omega=omega, offset=np.zeros(6))
    return robot, traj


def test_the_bounds_follow_the_rule_written_out(ur5):
    """``E_i`` is half of ``min_t`` (distance to the nearer limit less ``|q'_d| / a_i``)."""
    robot, traj = ur5
    rate = np.full(6, 20.0)
    b = supervisor_bounds(robot, traj, rate)
    q, v, _ = sample_period(traj, 256)
    lo, hi = robot.angle_limits()
    by_hand = 0.5 * np.min(np.minimum(q - lo - np.abs(v) / 20.0, hi - q - np.abs(v) / 20.0), axis=0)
    np.testing.assert_allclose(b["error"], by_hand, rtol=1e-12)
    np.testing.assert_array_equal(b["velocity"], robot.velocity_limit)


def test_a_reference_that_would_trip_it_is_refused_at_the_start(ur5):
    robot, _ = ur5
    # The elbow (limit pi) swung to 3.2 rad: past its limit, and its stop point with it.
    amp = np.array([0.1, 0.1, 3.2, 0.1, 0.1, 0.1])
    near = Sinusoid(amplitude=amp, omega=0.5, offset=np.zeros(6))
    with pytest.raises(ParameterError, match=r"joint 'elbow_joint'.*cannot be stopped"):
        Supervisor(PDController()).setup(robot, near, DT)
    fast = Sinusoid(amplitude=np.full(6, 1.0), omega=4.0, offset=np.zeros(6))
    with pytest.raises(ParameterError, match=r"above its velocity limit 3\.15"):
        Supervisor(PDController()).setup(robot, fast, DT)
    with pytest.raises(ParameterError, match="must be a Controller"):
        Supervisor("pd")


def test_a_runaway_is_stopped_within_the_limits_and_diverges_without_it(ur5):
    robot, traj = ur5
    lo, hi = robot.angle_limits()
    sup = Supervisor(Runaway())
    res = rbfnn.simulate(robot, sup, traj, 6.0, control_dt=DT)
    assert res.ok
    trip = res.meta["supervisor"]["trips"]
    assert len(trip) == 1 and trip[0]["joint"] == "shoulder_pan_joint"
    x = robot.angles(res.q)
    assert np.all(x >= lo) and np.all(x <= hi)
    assert np.all(np.abs(res.v) <= robot.velocity_limit * 1.05)
    # After the trip the safe law holds: the arm comes to rest.
    assert np.max(np.abs(res.v[-500:])) < 1e-2
    free = rbfnn.simulate(robot, Runaway(), traj, 6.0, control_dt=DT, on_divergence="return")
    xf = robot.angles(free.q)
    left = np.any(xf < lo) or np.any(xf > hi) or not free.ok
    assert left and np.max(np.abs(free.v)) > 3 * robot.velocity_limit[0]


def test_the_good_period_is_kept_and_learning_stops(ur5):
    """An RBFNN under supervision: a trip restores what the last good period ended with."""
    robot, traj = ur5
    ctrl = rbfnn.RBFNN(centers="kmeans", m=10)
    sup = Supervisor(ctrl, error_bound=1e-9)  # trips at the first error
    res = rbfnn.simulate(robot, sup, traj, 0.05, control_dt=DT)
    assert res.meta["supervisor"]["trips"][0]["limit"] == "error"
    np.testing.assert_array_equal(ctrl.weights_, np.zeros_like(ctrl.weights_))


def test_the_error_bound_admits_the_feedbacks_own_error():
    """On SO-101 PD's own error (0.24 rad on wrist_flex) is more than half the room its
    reference leaves: the bound is at least 3 times ``max_t |tau_d| / (K1 K2)`` (RNEA here, by
    hand), and a supervised PD run does not trip on it."""
    import pinocchio as pin

    from rbfnn.experiment import ExperimentConfig, build

    exp = build(ExperimentConfig(robot="so101", controller="pd", duration=2.0, supervise=True))
    res = exp.run()
    sup = exp.controller
    robot, traj = exp.robot, exp.trajectory
    q, v, a = sample_period(traj, 256)
    tau = np.array([pin.rnea(robot.model, robot.data, robot.configuration(q[k]), v[k], a[k])
                    for k in range(len(q))])  # fmt: skip
    feedback = np.abs(tau).max(axis=0) / (sup.K1_ * sup.K2_)
    room = supervisor_bounds(robot, traj, sup.rate_)["room"]
    np.testing.assert_allclose(sup.bounds_["error"], np.maximum(room, 3 * feedback), rtol=0.05)
    assert (np.abs(res.e).max(axis=0) > room).any()  # the room alone would have tripped it
    assert res.meta["supervisor"]["trips"] == []
