"""The capacity check against independent references: a direct least-squares fit of the
closed-form paper arm, the averaged learning law integrated step by step, and a run of the fitted
network whose tracking error the predicted floor must match."""

from __future__ import annotations

import numpy as np
import pytest
from test_robot import closed_form

import rbfnn
from rbfnn.capacity import capacity, fit_samples, learned_weights
from rbfnn.controllers.knowledge import Knowledge
from rbfnn.errors import ParameterError
from rbfnn.nodes import kmeans_centers, sample_zd
from rbfnn.rbf import GaussianRBF

DT = 1e-3


@pytest.fixture(scope="module")
def setup():
    robot = rbfnn.robots.load("paper_2dof")
    traj = rbfnn.trajectories.paper_trajectory()
    ctrl = rbfnn.PDController()
    ctrl.setup(robot, traj, DT)
    _, Z = sample_zd(traj, DT)
    C = kmeans_centers(Z, 20, seed=0, n_init=2)
    return robot, traj, ctrl, C


def test_fit_is_the_direct_least_squares_of_the_closed_form_torque(setup):
    robot, traj, ctrl, C = setup
    sigma = 0.5
    cap = capacity(robot, traj, C, sigma, DT, ctrl.K1_, ctrl.K2_, samples=512)
    # Independently: the closed-form torque averaged over each hold interval (midpoint and
    # two-point Gauss rules agree to O(dt^2)), Gaussian features written out, numpy lstsq.
    t = np.arange(512) * traj.period / 512
    q, v, a = traj.evaluate(t)
    x = (1 - 1 / np.sqrt(3)) / 2, (1 + 1 / np.sqrt(3)) / 2
    tau = np.zeros((512, 2))
    for xi in x:
        qh, vh, ah = traj.evaluate(t + xi * DT)
        for k in range(512):
            M, Cm, G = closed_form(qh[k], vh[k])
            tau[k] += 0.5 * (M @ ah[k] + Cm @ vh[k] + G)
    Z = np.hstack([q, v, a])
    S = np.exp(-((Z[:, None, :] - C[None]) ** 2).sum(-1) / sigma**2)
    W = np.linalg.lstsq(S, tau, rcond=None)[0]
    r = tau - S @ W
    np.testing.assert_allclose(cap.residual, np.sqrt((r**2).mean(0)), rtol=1e-6)
    np.testing.assert_allclose(cap.torque_rms, np.sqrt((tau**2).mean(0)), rtol=1e-9)
    assert np.all(cap.residual < 0.05 * cap.torque_rms)  # 20 nodes fit the paper's task


def test_finite_horizon_is_the_averaged_law_integrated(setup):
    robot, traj, _ctrl, C = setup
    Z, tau = fit_samples(robot, traj, DT, samples=256)
    S = GaussianRBF(C[:8], 0.6)(Z)
    rho, horizon = np.array([2.0, 5.0]), 40.0
    W = learned_weights(S, tau, rho, horizon)
    # Forward Euler on W' = rho (S^T tau - S^T S W) / K from W = 0, small steps.
    R, b = S.T @ S / len(S), S.T @ tau / len(S)
    Wi = np.zeros_like(W)
    h = 1e-3
    for _ in range(int(horizon / h)):
        Wi += h * rho * (b - R @ Wi)
    np.testing.assert_allclose(W, Wi, rtol=2e-3, atol=1e-6 * np.abs(Wi).max())
    # And an infinite horizon is the least-squares fit.
    np.testing.assert_allclose(
        learned_weights(S, tau), np.linalg.lstsq(S, tau, rcond=None)[0], rtol=1e-9
    )


def test_predicted_floor_matches_a_run_of_the_fitted_network(setup):
    robot, traj, ctrl, C = setup
    sigma = 0.5
    cap = capacity(robot, traj, C, sigma, DT, ctrl.K1_, ctrl.K2_)
    know = Knowledge(
        centers=C, sigma=sigma, weights_mean=cap.weights, weights_final=cap.weights,
        robot={"nv": 2},
    )  # fmt: skip
    T = traj.period
    res = rbfnn.simulate(robot, rbfnn.FrozenRBFNN(start_from=know), traj, duration=2 * T,
                         control_dt=DT)  # fmt: skip
    measured = np.array(res.metrics(window=(T, 2 * T - 1e-9))["MATE"])
    ratio = measured / cap.floor
    assert np.all((ratio > 0.6) & (ratio < 1.6)), ratio


def test_auto_nodes_grow_until_the_predicted_floor_meets_the_target(setup):
    from rbfnn.defaults import AUTO_WIDTHS, DEFAULT_M, auto_nodes, floor_target
    from rbfnn.nodes import default_sigma

    robot, traj, ctrl, _ = setup
    _, Z = sample_zd(traj, DT)
    args = (robot, traj, DT, Z, ctrl.K1_, ctrl.K2_)
    C, width, cap = auto_nodes(*args, n_init=1)
    assert len(C) == DEFAULT_M and np.all(cap.floor <= floor_target(traj))
    assert any(np.isclose(width, f * default_sigma(C)) for f in AUTO_WIDTHS)
    tight = 0.5 * cap.floor.max()
    C2, _, cap2 = auto_nodes(*args, n_init=1, target=np.full(2, tight))
    assert len(C2) > DEFAULT_M and cap2.floor.max() < cap.floor.max()


def test_k1_stays_below_the_slowest_feedback_mode():
    from rbfnn.defaults import _inertias, default_gains

    robot = rbfnn.robots.load("chain24")
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, seed=0)
    K1, K2 = default_gains(robot, traj, DT)
    k = np.sqrt(K2)
    slowest = min(
        np.linalg.eigvalsh(np.linalg.inv(M) * k[:, None] * k[None, :])[0]
        for M in _inertias(robot, traj, 64)
    )
    assert slowest < 20  # a chain's coupling makes a slow mode
    np.testing.assert_allclose(K1, 0.5 * slowest)


def test_sampled_law_is_stable_up_to_its_per_tick_bound():
    """The sampled law on its own, fed the quasi-static ``e2 = (tau - W^T S) / K2``, is LMS:
    its error contracts by ``1 - rho dt |S|^2`` a tick, stable just below 2 and not past it."""
    from rbfnn.controllers.law import SwitchingDelta

    rng = np.random.default_rng(0)
    S = np.exp(-rng.random(12))
    K2, tau, dt = np.array([3.0, 0.5]), np.array([2.0, -1.0]), 1e-3
    for share, grows in ((0.95, False), (1.05, True)):
        rho = share * 2 / (dt * S.dot(S))
        law = SwitchingDelta(rho * K2, 0.0, 1e12, dt)
        W = np.zeros((12, 2), order="F")
        law.reset(W)
        e2 = tau / K2
        for _ in range(400):
            law.step(W, S, e2, np.zeros(2, dtype=np.int64))
            e2 = (tau - S @ W) / K2
        assert (np.abs(e2 * K2).max() > np.abs(tau).max()) == grows


def test_default_learning_rate_keeps_a_wide_lattice_inside_the_law_bound(setup):
    """4096 lattice nodes of width 4 on the paper arm: |S|^2 reaches about 2000, so rho = 2
    at 1 kHz is twice past the sampled law's edge and diverges; the default stays inside it."""
    from rbfnn.defaults import NODE_RATE, STEP_SHARE, default_rate, feature_energy

    robot, traj, _, _ = setup
    wide = {"centers": "lattice", "lattice_levels": 4, "sigma": 4.0}
    net = rbfnn.RBFNN(**wide).setup(robot, traj, DT)
    mean, peak = feature_energy(net.centers_, net.sigma_, sample_zd(traj, DT)[1])
    assert 2.0 * DT * peak > 2  # rho = 2 is past the edge
    rho = net.gamma_ / net.K2_
    np.testing.assert_allclose(rho, min(NODE_RATE * 4096 / mean, STEP_SHARE / (DT * peak)))
    assert rho[0] * DT * peak <= 2 * STEP_SHARE + 1e-12
    # The cap on its own: a set whose mean is low but whose peak is high.
    assert default_rate(4096, (1e-3, peak), DT) == pytest.approx(STEP_SHARE / (DT * peak))
    capped = rbfnn.simulate(robot, rbfnn.RBFNN(**wide), traj, duration=1.0, control_dt=DT,
                            on_divergence="return")  # fmt: skip
    uncapped = rbfnn.simulate(robot, rbfnn.RBFNN(**wide, gamma_rate=2.0), traj, duration=1.0,
                              control_dt=DT, on_divergence="return")  # fmt: skip
    assert capped.status == "success" and uncapped.status == "diverged"


def _weakest(robot, traj, K):
    """min over the reference of lambda_min(K^-1/2 (K + sym H) K^-1/2), with H = d RNEA / dq by
    central differences of the joint angles (independent of Pinocchio's derivatives)."""
    from rbfnn.trajectories.sampling import sample_period

    q, v, a = sample_period(traj, 64)
    k, h, worst = 1.0 / np.sqrt(K), 1e-6, np.inf
    for qk, vk, ak in zip(q, v, a, strict=True):
        H = np.empty((robot.nv, robot.nv))
        for j in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[j] = h
            up, down = robot.configuration(qk + dq), robot.configuration(qk - dq)
            H[:, j] = (robot.rnea(up, vk, ak) - robot.rnea(down, vk, ak)) / (2 * h)
        S = np.eye(robot.nv) + 0.5 * (H + H.T) * k[:, None] * k[None, :]
        worst = min(worst, np.linalg.eigvalsh(S)[0])
    return worst


def test_gains_leave_half_the_static_stiffness_to_the_feedback():
    """A hobby-servo arm: gravity's pull on its light wrist exceeds K1 K2 of the inertia rule
    (no restoring force there); the default raises the gains until it takes at most half."""
    from pathlib import Path

    from rbfnn.defaults import closed_loop_rate, default_gains

    urdf = Path(__file__).parents[1] / "benchmarks" / "urdf" / "desktop_servo.urdf"
    robot = rbfnn.robots.load(str(urdf))
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, seed=0)
    K1, K2 = default_gains(robot, traj, DT)
    assert _weakest(robot, traj, K1 * K2) >= 0.5 - 1e-3
    assert closed_loop_rate(robot, traj, K2) <= 0.5 / DT * (1 + 1e-6)
    assert np.all(K1 <= 0.05 / DT + 1e-9) and K1.max() > K1.min()  # raised on some joints
    K1o, K2o = default_gains(robot, traj, DT, stiffness=-np.inf)
    assert _weakest(robot, traj, K1o * K2o) < 0
    ur5 = rbfnn.robots.load("ur5")
    traj5 = rbfnn.trajectories.FourierTrajectory.random(ur5, seed=0)
    inertia_only = default_gains(ur5, traj5, DT, stiffness=-np.inf)
    for got, alone in zip(default_gains(ur5, traj5, DT), inertia_only, strict=True):
        np.testing.assert_array_equal(got, alone)  # ample stiffness: untouched


PENDULUM = """<robot name="inverted">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0 0 0.2"/><mass value="1"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
</robot>
"""


@pytest.mark.parametrize("share, falls", [(0.8, True), (1.25, False)])
def test_static_stiffness_bound_on_an_inverted_pendulum(tmp_path, share, falls):
    """An upright pendulum (m g l = 1.96 N m/rad) under MBFF's exact feedforward, started 0.01
    rad off: its error obeys M e'' + K2 e' + (K1 K2 - m g l) e = 0, which grows past the bound
    K1 K2 = m g l and decays above it, as the stiffness rule of default_gains assumes."""
    from rbfnn.defaults import _weakest_stiffness
    from rbfnn.trajectories import Sinusoid

    urdf = tmp_path / "inverted.urdf"
    urdf.write_text(PENDULUM)
    robot = rbfnn.robots.load(str(urdf))
    traj = Sinusoid(amplitude=[0.01], omega=1.0, offset=[0.05])
    mgl = 1.0 * 9.81 * 0.2
    q, v, a = traj.evaluate(np.array([0.0]))
    H = robot.rnea_stiffness(robot.configuration(q[0]), v[0], a[0])
    assert H[0, 0] == pytest.approx(-mgl * np.cos(0.05), rel=1e-9)
    K1, K2 = share * mgl / 0.5, 0.5
    lam, _ = _weakest_stiffness(np.array([K1 * K2]), [H])
    assert (lam < 0) == falls
    res = rbfnn.simulate(robot, rbfnn.MBFF(K1=K1, K2=K2), traj, duration=8.0, control_dt=DT,
                         q0=robot.configuration(q[0] + 0.01), on_divergence="return")  # fmt: skip
    err = np.abs(res.e[:, 0])
    assert (err[-1] > 0.3) == falls and (err[-1] < 1e-3) == (not falls)


def test_auto_width_replaces_the_rule_only_for_a_clear_gain(setup, monkeypatch):
    """On the paper arm 1.5 times the spacing rule predicts a floor about 2.2 times lower:
    below WIDTH_GAIN = 3 the controller keeps the rule; with the gain lowered to 1 it takes the
    wider width, the one auto_nodes reports."""
    import rbfnn.defaults as defaults
    from rbfnn.nodes import default_sigma

    robot, traj, _, _ = setup
    kept = rbfnn.RBFNN().setup(robot, traj, DT)
    assert kept.sigma_ == pytest.approx(default_sigma(kept.centers_))
    monkeypatch.setattr(defaults, "WIDTH_GAIN", 1.0)
    wider = rbfnn.RBFNN().setup(robot, traj, DT)
    assert wider.sigma_ == pytest.approx(1.5 * default_sigma(wider.centers_))
    _, Z = sample_zd(traj, DT)
    _, width, _ = defaults.auto_nodes(robot, traj, DT, Z, wider.K1_, wider.K2_)
    assert wider.sigma_ == pytest.approx(width)


def test_stiffness_share_must_be_below_one(setup):
    from rbfnn.defaults import default_gains
    from rbfnn.errors import ParameterError

    robot, traj, _, _ = setup
    with pytest.raises(ParameterError, match="'stiffness' parameter of default_gains"):
        default_gains(robot, traj, DT, stiffness=1.0)


def test_declared_dry_friction_takes_more_and_narrower_nodes(paper_robot):
    """The torque to learn steps by 2 F_c at each reversal: with the plant's dry friction
    known (identified), m="auto" takes more, narrower nodes, the engine passes it, and the
    network tracks the friction it learns more closely than the nodes of the rule without it."""
    from rbfnn.controllers.rbfnn import RBFNN

    traj = rbfnn.trajectories.paper_trajectory()
    plain = RBFNN().setup(paper_robot, traj, 1e-3)
    none = RBFNN().setup(paper_robot, traj, 1e-3, friction=[0.0, 0.0])
    assert none.friction_ is None
    np.testing.assert_array_equal(none.centers_, plain.centers_)
    dry = RBFNN().setup(paper_robot, traj, 1e-3, friction=[0.5, 0.5])
    assert dry.rbf_.m > plain.rbf_.m and dry.sigma_ < plain.sigma_
    with pytest.raises(ParameterError, match=r"'friction' parameter of RBFNN\.setup"):
        RBFNN().setup(paper_robot, traj, 1e-3, friction=[-0.5, 0.0])

    # The plant's own coulomb is unknown to the controllers; an identified one is told.
    assert rbfnn.Plant(paper_robot, coulomb=0.5).dry_friction is None
    plant = rbfnn.Plant(paper_robot, coulomb=0.5, known_coulomb=0.5)
    assert list(plant.dry_friction) == [0.5, 0.5] and rbfnn.Plant(paper_robot).dry_friction is None
    ruled = RBFNN()
    res = rbfnn.simulate(paper_robot, ruled, traj, 60.0, plant=plant)
    np.testing.assert_array_equal(ruled.centers_, dry.centers_)
    fixed = rbfnn.simulate(paper_robot, RBFNN(m=plain.rbf_.m, sigma=plain.sigma_), traj, 60.0,
                           plant=plant)  # fmt: skip
    mate = max(res.metrics(window=traj.period)["MATE"])
    assert mate < 0.5 * max(fixed.metrics(window=traj.period)["MATE"])
