"""The linearized sampled loop against the engine, and the gain rule that uses it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import rbfnn
from rbfnn.controllers import PID
from rbfnn.defaults import default_gains
from rbfnn.engine import loop_lag
from rbfnn.errors import ParameterError, SimulationDiverged
from rbfnn.experiment import ExperimentConfig, build_trajectory
from rbfnn.robots import load
from rbfnn.sampled_loop import LoopLag, loop_matrix, spectral_radius
from rbfnn.trajectories import FourierTrajectory
from rbfnn.trajectories.sampling import sample_period

DT = 1e-3
#: The hobby profile's linear part: a tick each way, a 20 Hz filter on the difference.
HOBBY = LoopLag(sensor_delay=1, command_delay=1, velocity="diff", cutoff=20.0)


@pytest.fixture(scope="module")
def so101():
    # The generator's seed 0 (the arm's default before the clearance check): the reference
    # whose hobby loop rings, which this module's tests are about.
    robot = load("so101")
    return robot, FourierTrajectory.random(robot)


def _worst(robot, traj, K1, K2, lag):
    """The largest spectral radius along the reference, and the frequency of that eigenvalue."""
    q, v, a = sample_period(traj, 32)
    rho, hz = 0.0, 0.0
    for c, vk, ak in zip(robot.configuration(q), v, a, strict=True):
        H = robot.rnea_stiffness(c, vk, ak)
        w = np.linalg.eigvals(loop_matrix(robot.mass_matrix(c), 0.5 * (H + H.T), K1, K2, DT, lag))
        k = int(np.argmax(np.abs(w)))
        if abs(w[k]) > rho:
            rho, hz = float(abs(w[k])), float(abs(np.angle(w[k])) / (2 * np.pi * DT))
    return rho, hz


def _ringing(robot, traj, K1, K2):
    """PD behind the hobby loop's delays and filter for 4 s: the strongest frequency of the
    last second's torque on the worst joint, and its share of the torque's variation."""
    sensing = rbfnn.Sensing(velocity="diff:20", delay=1)
    actuation = rbfnn.Actuation(delay=1)
    res = rbfnn.simulate(robot, PID(K1=K1, K2=K2), traj, 4.0, control_dt=DT, sensing=sensing,
                         actuation=actuation, on_divergence="return")  # fmt: skip
    tau = res.tau_applied[-1000:]
    j = int(np.argmax(np.ptp(tau, axis=0)))
    spectrum = np.abs(np.fft.rfft(tau[:, j] - tau[:, j].mean()))
    f = np.fft.rfftfreq(1000, DT)
    return float(f[np.argmax(spectrum)]), float(np.sum(spectrum[f > 25] ** 2) / np.sum(spectrum**2))


def test_the_loop_matrix_predicts_where_the_engine_rings(so101):
    robot, traj = so101
    K1, K2 = default_gains(robot, traj, DT)  # the ideal loop's gains
    rho, hz = _worst(robot, traj, K1, K2, HOBBY)
    assert rho > 1.0  # unstable behind the hobby loop's lag ...
    assert _worst(robot, traj, K1, K2, LoopLag())[0] < 1.0  # ... stable on the ideal loop
    peak, share = _ringing(robot, traj, K1, K2)
    assert abs(peak - hz) < 5.0  # the engine rings where the eigenvalue says
    assert share > 0.5
    K1, K2 = default_gains(robot, traj, DT, lag=HOBBY)
    assert _worst(robot, traj, K1, K2, HOBBY)[0] < 1.0
    assert _worst(robot, traj, K1, 2 * K2, HOBBY)[0] < 1.0  # a gain margin of 2
    assert _ringing(robot, traj, K1, K2)[1] < 0.05


def test_the_delay_free_loop_is_the_ideal_one_to_the_bit(so101):
    """Without lag the matrix is the exact hold of the continuous loop, and the rule skips."""
    robot, traj = so101
    K1, K2 = default_gains(robot, traj, DT)
    for lag in (None, LoopLag(), LoopLag(velocity="sensor")):
        K1b, K2b = default_gains(robot, traj, DT, lag=lag)
        np.testing.assert_array_equal(K1b, K1)
        np.testing.assert_array_equal(K2b, K2)
    # One joint, no gravity, the true velocity: the hold of x'' = u / m with u = -k2 (x' + k1 x)
    # held over a tick, written out by hand.
    m, k1, k2 = 2.0, 5.0, 400.0
    A = loop_matrix(np.array([[m]]), np.zeros((1, 1)), np.array([k1]), np.array([k2]), DT,
                    LoopLag(velocity="sensor"))  # fmt: skip
    h = DT
    by_hand = np.array(
        [
            [1 - h**2 * k2 * k1 / (2 * m), h - h**2 * k2 / (2 * m)],
            [-h * k2 * k1 / m, 1 - h * k2 / m],
        ]
    )
    assert spectral_radius(A) == pytest.approx(spectral_radius(by_hand), rel=1e-12)


def test_the_engine_hands_the_loop_to_the_gain_rule(so101):
    robot, traj = so101
    sensing = rbfnn.Sensing(encoder_counts=4096, velocity="diff:20", delay=1)
    actuation = rbfnn.Actuation(delay=1, no_load_speed=4.7)
    assert loop_lag(sensing, actuation) == HOBBY
    assert (
        loop_lag(None, None) is None and loop_lag(rbfnn.Sensing(encoder_counts=4096), None) is None
    )
    pd = PID()
    rbfnn.simulate(robot, pd, traj, 0.01, control_dt=DT, sensing=sensing, actuation=actuation)
    np.testing.assert_array_equal(pd.K2_, default_gains(robot, traj, DT, lag=HOBBY)[1])
    with pytest.raises(ParameterError, match=r"'lag' parameter of PID\.setup must be a LoopLag"):
        PID().setup(robot, traj, DT, lag="hobby")
    with pytest.raises(ParameterError, match="'velocity' parameter of LoopLag"):
        LoopLag(velocity="diff:20")


def test_no_stable_gains_is_a_warning_with_the_least_unstable():
    """The desktop servo arm without its servos' rotor behind the hobby loop's lag: slowing its
    wrist below the filter leaves too little stiffness against gravity on its 5e-6 kg m^2 last
    link, so no limit works."""
    from pathlib import Path

    from rbfnn.experiment import build_robot

    urdf = Path(__file__).parent.parent / "benchmarks" / "urdf" / "desktop_servo.urdf"
    config = ExperimentConfig(robot=str(urdf), controller="pd")
    robot = build_robot(config)
    traj = build_trajectory(config, robot)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        K1, K2 = default_gains(robot, traj, DT, lag=HOBBY)
    assert any("no gains of the sampled-loop rule" in str(w.message) for w in caught)
    assert np.all(K2 > 0) and np.all(K1 > 0)


def test_the_learned_torque_joins_the_loop_as_written_by_hand():
    """One joint, no gravity, the true velocity: the hold of ``x'' = (c + u) / m`` with ``u``
    learning ``u <- u + g c`` from the feedback ``c = -k2 (x' + k1 x)``."""
    m, k1, k2, g = 2.0, 5.0, 400.0, 0.3
    A = loop_matrix(np.array([[m]]), np.zeros((1, 1)), np.array([k1]), np.array([k2]), DT,
                    LoopLag(velocity="sensor"), learning=g)  # fmt: skip
    h = DT
    c = np.array([-k2 * k1, -k2])  # the feedback's row over (x, x')
    Ad = np.array([[1.0, h], [0.0, 1.0]])
    Bd = np.array([h**2 / (2 * m), h / m])
    # The state is (x_k, x_{k-1}, x'_k, w_{k-1}, u_k): the sensor-velocity loop carries the
    # difference's and the filter's blocks unused.
    x, xp, u = 0, 2, 4
    for col, by_hand in ((x, Ad[:, 0] + Bd * c[0]), (xp, Ad[:, 1] + Bd * c[1]), (u, Bd)):
        np.testing.assert_allclose(A[[x, xp], col], by_hand, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(A[u, [x, xp, u]], [g * c[0], g * c[1], 1.0], rtol=1e-12)


def test_a_lattice_behind_the_industrial_loop_learns_at_a_rate_it_keeps():
    """The finger's 19,683-node lattice: the sampled-law cap alone (``rho dt max |S|^2`` =
    0.5) diverges within 5 s behind a tick of command delay and a differenced velocity; the
    lag's check lowers the rate, and the same run holds. K-means nodes keep their rate."""
    from rbfnn.defaults import learning_step
    from rbfnn.experiment import build

    cfg = ExperimentConfig(robot="finger_edu", controller="rbfnn-l", duration=5.0,
                           profile="industrial", armature=0.0)  # fmt: skip
    ex = build(cfg)
    res = ex.run(progress=False)
    ctrl = ex.controller
    rule = rbfnn.defaults.default_gamma(ctrl.K2_, m=ctrl.rbf_.m, energy=ctrl.energy_, dt=DT)
    share = float(np.max(ctrl.gamma_ / rule))
    assert share < 0.5
    assert np.isfinite(res.q).all() and max(res.metrics()["MATE"]) < 0.05
    fast = build(cfg.replace(params={"gamma_rate": float(np.max(rule / ctrl.K2_))}))
    with pytest.raises(SimulationDiverged):
        fast.run()
    # The ideal loop, and K-means nodes behind the hobby loop's lag, keep the step they have.
    robot = load("so101")
    traj = build_trajectory(ExperimentConfig(robot="so101", controller="pd"), robot)
    K1, K2 = default_gains(robot, traj, DT, lag=HOBBY)
    assert learning_step(robot, traj, K1, K2, DT, None, 0.5) == 0.5
    assert learning_step(robot, traj, K1, K2, DT, HOBBY, 0.003) == 0.003
