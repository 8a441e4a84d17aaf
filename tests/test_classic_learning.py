"""Slotine-Li adaptive control and iterative learning control, against independent references."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_same_run

import rbfnn
from rbfnn.batch import simulate_batch
from rbfnn.controllers.ilc import q_filter
from rbfnn.controllers.slotine_li import (
    inertial_parameters,
    project_consistent,
    pseudo_inertias,
    slotine_li_regressor,
)
from rbfnn.errors import ParameterError

K1, K2 = [10.0, 6.0], [3.0, 1.8]


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova"])
def test_the_regressor_is_m_a_r_plus_c_v_r_plus_g(name):
    """Against Pinocchio's Christoffel Coriolis matrix, CRBA and gravity (Kinova: nq != nv)."""
    robot = rbfnn.robots.load(name)
    m, d = robot.model, robot.data
    theta = inertial_parameters(robot)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = pin.randomConfiguration(m)
        v, v_r, a_r = rng.normal(size=(3, robot.nv))
        Y = slotine_li_regressor(m, d, q, v, v_r, a_r)
        M = pin.crba(m, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(m, d, q, v)
        g = pin.computeGeneralizedGravity(m, d, q)
        expected = (M - np.diag(m.armature)) @ a_r + C @ v_r + g
        np.testing.assert_allclose(Y @ theta, expected, rtol=0, atol=1e-10)


@pytest.mark.parametrize("regressor", ["measured", "desired", "mixed"])
def test_with_the_true_parameters_the_feedforward_is_rnea_at_zero_error(regressor):
    """A chain with armature: Y theta plus the armature term is RNEA at the desired state."""
    from rbfnn.experiment import ExperimentConfig, build_trajectory

    robot = rbfnn.robots.load("chain12")
    traj = build_trajectory(ExperimentConfig(robot="chain12"), robot)
    ctrl = rbfnn.SlotineLi(regressor=regressor).setup(robot, traj, 1e-3)
    assert ctrl.regressor_ == regressor
    t = np.array([0.0, 1.3, 2.9])
    qd, vd, ad = traj.evaluate(t)
    feats = ctrl.features(t, qd, vd, ad)
    for k in range(3):
        q = robot.configuration(qd[k])
        fb, ff = ctrl.step(np.zeros(12), np.zeros(12), q, vd[k], feats[k])
        np.testing.assert_allclose(ff, robot.rnea(q, vd[k], ad[k]), rtol=0, atol=1e-9)
        assert not fb.any()
    np.testing.assert_array_equal(ctrl.theta_, ctrl.theta0_)  # no error, nothing learned


def test_the_desired_compensation_is_rnea_of_the_reference_whatever_the_measurement():
    """``regressor="desired"``: the feedforward is the model's RNEA along the reference,
    however far the measured state is from it. ``"auto"`` takes the mixed law (the measured
    regressor in the torque, the desired one in the law) where the loop's velocity is
    differenced from positions, the measured regressor on the ideal loop."""
    from rbfnn.experiment import ExperimentConfig, build_trajectory
    from rbfnn.sampled_loop import LoopLag

    robot = rbfnn.robots.load("kinova")  # continuous joints: nq != nv
    traj = build_trajectory(ExperimentConfig(robot="kinova"), robot)
    diff = LoopLag(velocity="diff")
    assert rbfnn.SlotineLi().setup(robot, traj, 1e-3, lag=diff).regressor_ == "mixed"
    assert rbfnn.SlotineLi().setup(robot, traj, 1e-3).regressor_ == "measured"
    ctrl = rbfnn.SlotineLi(regressor="desired").setup(robot, traj, 1e-3, lag=diff)
    rng = np.random.default_rng(3)
    t = np.array([0.4, 2.2])
    qd, vd, ad = traj.evaluate(t)
    feats = ctrl.features(t, qd, vd, ad)
    for k in range(2):
        q = robot.configuration(qd[k] + rng.normal(0, 0.3, robot.nv))
        v = vd[k] + rng.normal(0, 1.0, robot.nv)
        ctrl.reset()
        _, ff = ctrl.step(rng.normal(0, 0.1, robot.nv), rng.normal(0, 1, robot.nv), q, v, feats[k])
        want = pin.rnea(robot.model, robot.model.createData(), robot.configuration(qd[k]), vd[k],
                        ad[k])  # fmt: skip
        np.testing.assert_allclose(ff, want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("regressor", ["measured", "mixed"])
def test_a_retune_to_the_rotor_the_guard_found_puts_it_in_the_torque(regressor):
    """The learning guard retunes the gains to the arm the loop's response shows (its rotor
    beyond the model's); Slotine-Li's torque then carries that rotor: at zero error its
    feedforward is the RNEA of the model with the rotor."""
    from rbfnn.experiment import ExperimentConfig, build_trajectory
    from rbfnn.robots import with_armature
    from rbfnn.sampled_loop import LoopLag

    robot = rbfnn.robots.load("ur5")
    traj = build_trajectory(ExperimentConfig(robot="ur5"), robot)
    lag = LoopLag(velocity="diff") if regressor == "mixed" else None
    ctrl = rbfnn.SlotineLi().setup(robot, traj, 1e-3, lag=lag)
    assert ctrl.regressor_ == regressor
    extra = np.array([0.0, 0.05, 0.0, 0.02, 0.0, 0.1])
    ctrl.retune(ctrl.K1_ * 0.5, ctrl.K2_ * 2.0, with_armature(robot, extra))
    truth = with_armature(robot, extra)
    t = np.array([0.7])
    qd, vd, ad = traj.evaluate(t)
    feat = ctrl.features(t, qd, vd, ad)[0]
    q = robot.configuration(qd[0])
    _, ff = ctrl.step(np.zeros(6), np.zeros(6), q, vd[0], feat)
    np.testing.assert_allclose(ff, truth.rnea(q, vd[0], ad[0]), rtol=0, atol=1e-9)
    ctrl.retune(ctrl.K1_, ctrl.K2_, robot)  # a later retune that shows no rotor
    _, ff = ctrl.step(np.zeros(6), np.zeros(6), q, vd[0], feat)
    np.testing.assert_allclose(ff, robot.rnea(q, vd[0], ad[0]), rtol=0, atol=1e-9)


@pytest.mark.filterwarnings("ignore:baxter_left")  # its stand-in collision geometry
def test_on_differenced_encoder_velocity_the_measured_law_inflates_the_inertias():
    """Baxter's wrist on a velocity differenced from 2^17 counts: the measured regressor's law
    raises the wrist's inertia estimate steadily (the velocity noise in both a_r and s); the
    laws on the desired regressor (the desired compensation, and the mixed law whose torque
    keeps the measured regressor) do not."""
    from rbfnn.experiment import ExperimentConfig, build

    drift = {}
    for regressor in ("measured", "desired", "mixed"):
        cfg = ExperimentConfig(robot="baxter_left", controller="slotine-li", duration=4.0,
                               encoder_counts=2**17, velocity="diff",
                               params={"regressor": regressor})  # fmt: skip
        exp = build(cfg)
        exp.run(progress=False)
        ctrl = exp.controller
        I_zz = slice(-1, None)  # the last body's inertia about its joint axis (z)
        theta, theta0 = ctrl.theta_[-10:], ctrl.theta0_[-10:]
        drift[regressor] = float((theta[I_zz] - theta0[I_zz])[0] / theta0[I_zz][0])
    assert drift["measured"] > 1.0  # more than doubled in 4 s
    assert abs(drift["desired"]) < 0.1 * drift["measured"]
    assert abs(drift["mixed"]) < 0.1 * drift["measured"]


def test_the_projection_keeps_every_body_physically_consistent():
    robot = rbfnn.robots.load("ur5")
    theta = inertial_parameters(robot)
    floor = 1e-6 * np.trace(pseudo_inertias(theta), axis1=1, axis2=2)
    bad = theta.copy()
    bad[10 * 5] = -0.3  # a negative mass on the last body
    bad[10 * 2 + 4] -= 5.0  # and an inertia no body can have on the third
    fixed = project_consistent(bad, floor)
    eig = np.linalg.eigvalsh(pseudo_inertias(fixed))
    assert (eig >= floor[:, None] * (1 - 1e-9)).all() and fixed[10 * 5] > 0
    good = project_consistent(theta, np.zeros(len(floor)))  # consistent: left as it is
    np.testing.assert_allclose(good, theta, rtol=1e-9, atol=1e-12)


def test_slotine_li_learns_a_payload_it_was_not_told(paper_traj):
    """The paper arm with 1 kg at its tool: the last body's mass estimate grows toward it."""
    robot = rbfnn.robots.load("paper_2dof")
    plant = rbfnn.Plant(rbfnn.robots.with_payload(robot, 1.0))
    ctrl = rbfnn.SlotineLi(K1, K2)
    res = rbfnn.simulate(robot, ctrl, paper_traj, 60.0, control_dt=0.01, plant=plant)
    start, now = ctrl.body_masses(ctrl.theta0_)[-1], ctrl.body_masses()[-1]
    assert now - start > 0.3  # of the 1 kg the URDF does not have
    pd = rbfnn.simulate(robot, rbfnn.PDController(K1, K2), paper_traj, 60.0, control_dt=0.01,
                        plant=plant)  # fmt: skip
    last = paper_traj.period
    assert max(res.metrics(last)["MATE"]) < max(pd.metrics(last)["MATE"]) / 5


def test_ilc_halves_its_error_period_by_period(paper_robot, paper_traj):
    """With L = 0.5 each period's feedback torque is half learned: the error falls like 2^-j."""
    ctrl = rbfnn.ILC(K1, K2, gain=0.5)
    res = rbfnn.simulate(paper_robot, ctrl, paper_traj, 10 * paper_traj.period, control_dt=0.01)
    T = paper_traj.period
    peaks = [np.abs(res.e[(res.t >= j * T) & (res.t < (j + 1) * T)]).max() for j in range(10)]
    ratios = np.array(peaks[3:]) / np.array(peaks[2:-1])
    assert (ratios < 0.75).all() and peaks[-1] < peaks[1] / 30, peaks
    assert ctrl.periods_ == 9 and ctrl.n_ == 628  # 2 pi s at 0.01 s: 628.3 ticks a period


def test_the_q_filter_is_zero_phase_and_low_pass():
    n, T = 1000, 2.0
    t = np.arange(n) * T / n
    slow = np.sin(2 * np.pi * 1.0 * t)  # 1 Hz, far below the 10 Hz cutoff
    fast = np.sin(2 * np.pi * 100.0 * t)
    Q = q_filter(n, T, cutoff=10.0)
    out = np.fft.irfft(np.fft.rfft(slow + fast) * Q, n=n)
    np.testing.assert_allclose(out, Q[2] * slow + Q[200] * fast, atol=1e-12)  # no phase shift
    assert Q[2] > 0.999 and Q[200] < 1e-3


def test_ilc_needs_ten_ticks_a_period(paper_robot, paper_traj):
    with pytest.raises(ParameterError, match="ILC needs at least 10 control ticks per period"):
        rbfnn.ILC(K1, K2).setup(paper_robot, paper_traj, 1.0)
    with pytest.raises(ParameterError, match=r"'gain' parameter of ILC must be in \(0, 1\]"):
        rbfnn.ILC(gain=1.5)


def test_both_run_in_a_batch_as_alone(paper_robot, paper_traj):
    def make():
        return [rbfnn.SlotineLi(K1, K2), rbfnn.ILC(K1, K2), rbfnn.PID(K1, K2),
                rbfnn.SlotineLi(K1, K2, friction="both")]  # fmt: skip

    batch = simulate_batch(paper_robot, make(), paper_traj, 15.0, control_dt=0.01)
    for ctrl, res in zip(make(), batch, strict=True):
        seq = rbfnn.simulate(paper_robot, ctrl, paper_traj, 15.0, control_dt=0.01)
        assert_same_run(res, seq)


def test_their_learned_state_round_trips(paper_robot, paper_traj):
    a = rbfnn.SlotineLi(K1, K2, friction="viscous").setup(paper_robot, paper_traj, 0.01)
    rbfnn.simulate(paper_robot, a, paper_traj, 2.0, control_dt=0.01, setup=False)
    b = rbfnn.SlotineLi(K1, K2, friction="viscous").setup(paper_robot, paper_traj, 0.01)
    b.set_state(a.state())
    np.testing.assert_array_equal(b.theta_, a.theta_)
    assert len(a.theta_) == 20 + 2 and (a.theta_[20:] >= 0).all()
    c = rbfnn.ILC(K1, K2).setup(paper_robot, paper_traj, 0.01)
    rbfnn.simulate(paper_robot, c, paper_traj, 15.0, control_dt=0.01, setup=False)
    d = rbfnn.ILC(K1, K2).setup(paper_robot, paper_traj, 0.01)
    d.set_state(c.state())
    np.testing.assert_array_equal(d.table_, c.table_)
    with pytest.raises(ParameterError, match="'table' state of ILC must have shape"):
        d.set_state({"table": np.zeros(3)})


@pytest.mark.parametrize(
    "controller, extra",
    [
        ("slotine-li", ["--payload", "1", "--param", "friction=both", "--nominal-scale", "1.2"]),
        ("ilc", ["--friction", "0.5", "--param", "gain=0.8", "--param", "advance=1"]),
    ],
)
def test_rbfnn_run_takes_them_with_every_option(controller, extra, tmp_path, capsys):
    import json

    from rbfnn.cli import main

    argv = ["run", "--robot", "paper_2dof", "--controller", controller, "--duration", "13",
            "--quiet", "--out", str(tmp_path), *extra]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    doc = json.loads((tmp_path / "run.json").read_text())
    assert doc["status"] == "success" and doc["controller"]["controller"] == controller
    assert len(json.loads((tmp_path / "metrics.json").read_text())["MATE"]) == 2


def test_they_can_be_swept(tmp_path):
    from rbfnn.sweep import run_sweep, spec_from_dict

    spec = spec_from_dict(
        {
            "experiment": {"robot": "paper_2dof", "controller": "ilc", "duration": 26.0,
                           "rate": 100.0, "params": {"K1": K1, "K2": K2}},
            "grid": {"gain": [0.2, 0.8], "advance": [0, 2]},
        }
    )  # fmt: skip
    recs = run_sweep(spec, tmp_path, jobs=1, batch=4, progress=False, log=lambda s: None)
    assert [r["status"] for r in recs] == ["success"] * 4
    # A larger learning gain learns more in the three updates.
    by = {(r["point"]["gain"], r["point"]["advance"]): max(r["metrics"]["MATE"]) for r in recs}
    assert by[(0.8, 2)] < by[(0.2, 2)] / 3 and by[(0.8, 0)] < by[(0.2, 0)] / 3, by


def test_pseudo_inertias_are_pinocchio_s():
    robot = rbfnn.robots.load("panda")
    m = robot.model
    ours = pseudo_inertias(inertial_parameters(robot))
    theirs = np.array([m.inertias[i].toPseudoInertia().toMatrix() for i in range(1, m.njoints)])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-14)


def test_ilc_takes_more_calls_in_a_period_than_it_has_ticks(paper_robot, paper_traj):
    """A loop of one's own may call it faster than its control period: nothing overflows."""
    ctrl = rbfnn.ILC(K1, K2).setup(paper_robot, paper_traj, 0.01)
    t = np.linspace(0.0, 0.99 * paper_traj.period, 3 * ctrl.n_)  # one period, three times as dense
    feats = ctrl.features(t, *paper_traj.evaluate(t))
    zero = np.zeros(2)
    for row in feats:
        ctrl.step(zero, np.ones(2), zero, zero, row)
    ctrl.step(
        zero,
        zero,
        zero,
        zero,
        ctrl.features(np.array([paper_traj.period]), *paper_traj.evaluate([paper_traj.period]))[0],
    )
    assert ctrl.periods_ == 1 and np.isfinite(ctrl.table_).all() and ctrl.table_.any()


def test_the_bound_holds_the_estimate_in_its_ellipsoid(paper_robot, paper_traj):
    """Friction the model cannot represent drives the law; the bound keeps each body within
    ``bound`` times its own size, in the metric Gamma^-1, and friction columns within range."""
    plant = rbfnn.Plant(paper_robot, viscous=2.0)
    ctrl = rbfnn.SlotineLi(K1, K2, bound=0.05, friction="coulomb")
    rbfnn.simulate(paper_robot, ctrl, paper_traj, 40.0, control_dt=0.01, plant=plant)
    g = ctrl.gamma_[:20].reshape(2, 10)
    dev = (ctrl.theta_[:20] - ctrl.theta0_[:20]).reshape(2, 10)
    size = (dev**2 / g).sum(axis=1)
    limit = 0.05**2 * (ctrl.theta0_[:20].reshape(2, 10) ** 2 / g).sum(axis=1)
    assert ctrl.bounded_ > 0 and (size <= limit * (1 + 1e-9)).all()
    assert (ctrl.theta_[20:] >= 0).all() and (ctrl.theta_[20:] <= ctrl._fmax).all()
