"""The real loop in the engine: sensing and actuation against hand-written loops and closed-form
dynamics, batches against their runs, and the ideal loop left as it is."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_same_run
from test_robot import closed_form

import rbfnn
from rbfnn.errors import ParameterError

DT = 1e-3
K1, K2 = np.array([8.0]), np.array([0.6])


def hand_loop(robot, traj, n, sensor_delay=0, command_delay=0, aligned=True):
    """PD on a one-joint arm, written out: semi-implicit Euler over pin.aba, the controller
    seeing the state of tick max(k - sensor_delay, 0) and comparing it with the reference of
    that tick (``aligned``) or of tick k, the plant receiving the command of tick
    k - command_delay (zero before)."""
    m, d = robot.model, robot.model.createData()
    qd, vd, _ = traj.evaluate(np.arange(n) * DT)
    q, v = qd[0].copy() + 0.05, vd[0].copy()
    states, cmds, applied = [], [], []
    for k in range(n):
        states.append((q.copy(), v.copy()))
        seen = max(k - sensor_delay, 0)
        qs, vs = states[seen]
        r = seen if aligned else k
        cmds.append(K2 * ((vd[r] - vs) + K1 * (qd[r] - qs)))
        tau = cmds[k - command_delay] if k >= command_delay else np.zeros(1)
        applied.append(tau)
        v = v + DT * pin.aba(m, d, q, v, tau)
        q = q + DT * v
    return np.array([s[0] for s in states]), np.array(cmds), np.array(applied)


@pytest.mark.parametrize("aligned", [True, False])
@pytest.mark.parametrize("sensor_delay, command_delay", [(0, 3), (2, 0), (1, 2)])
def test_delays_are_the_undelayed_law_k_ticks_late(sensor_delay, command_delay, aligned):
    robot = rbfnn.robots.chain(1, seed=0)
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, seed=0)
    n = 400
    q_hand, cmd_hand, applied_hand = hand_loop(robot, traj, n, sensor_delay, command_delay, aligned)
    qd0, vd0, _ = traj.evaluate(np.zeros(1))
    res = rbfnn.simulate(
        robot,
        rbfnn.PDController(K1, K2),
        traj,
        n * DT,
        integrator="euler",
        q0=qd0[0] + 0.05,
        v0=vd0[0],
        sensing=rbfnn.Sensing(delay=sensor_delay, align_reference=aligned),
        actuation=rbfnn.Actuation(delay=command_delay),
    )
    np.testing.assert_allclose(res.q, q_hand, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tau, cmd_hand, rtol=0, atol=1e-12)
    if command_delay:
        np.testing.assert_allclose(res.tau_applied, applied_hand, rtol=0, atol=1e-12)
    if sensor_delay:  # the controller saw the state sensor_delay ticks late
        np.testing.assert_array_equal(res.q_meas[sensor_delay:], res.q[:-sensor_delay])


def test_the_rotor_inertia_adds_to_the_closed_form_mass_matrix(paper_robot):
    J = np.array([0.05, 0.02])
    q0, v0 = np.array([0.3, -0.4]), np.array([0.5, -1.0])
    tau = np.array([1.0, 0.3])

    class Hold(rbfnn.Controller):
        """Commands one torque, always."""

        def step(self, e, de, q, v, feat):
            return tau.copy(), np.zeros(2)

    res = rbfnn.simulate(
        paper_robot, Hold(), rbfnn.trajectories.paper_trajectory(), 2 * DT, integrator="euler",
        q0=q0, v0=v0, actuation=rbfnn.Actuation(armature=J),
    )  # fmt: skip
    M, C, G = closed_form(q0, v0)
    a = np.linalg.solve(M + np.diag(J), tau - C @ v0 - G)
    np.testing.assert_allclose(res.v[1], v0 + DT * a, rtol=0, atol=1e-12)
    assert res.meta["plant"]["armature"] == J.tolist()
    assert not paper_robot.model.armature.any()  # the controller's model is untouched


def test_a_noisy_batch_equals_its_runs_one_by_one(paper_robot, paper_traj):
    sensings = [
        rbfnn.Sensing(encoder_counts=2**14, position_noise=1e-4, velocity="diff:80", seed=s)
        for s in (1, 2)
    ] + [rbfnn.Sensing(velocity="sensor", velocity_noise=1e-3, delay=1, seed=3), None]
    acts = [rbfnn.Actuation(delay=1), None, rbfnn.Actuation(slew=500.0, armature=0.01), None]

    # Networks of different sizes: each runs its one-run law in the batch too (two of one size
    # share a stacked law, whose sums round differently, about 1e-12 rad over these 3 s).
    def make():
        return [rbfnn.RBFNN(m=20), rbfnn.PID(), rbfnn.MBFF(), rbfnn.RBFNN(m=30)]

    kw = dict(control_dt=0.005)
    batch = rbfnn.simulate_batch(paper_robot, make(), paper_traj, 3.0, sensing=sensings,
                                 actuation=acts, **kw)  # fmt: skip
    for ctrl, s, a, got in zip(make(), sensings, acts, batch, strict=True):
        one = rbfnn.simulate(paper_robot, ctrl, paper_traj, 3.0, sensing=s, actuation=a, **kw)
        assert_same_run(got, one)
        for key in ("q_meas", "v_meas", "tau_applied"):
            x, y = getattr(got, key), getattr(one, key)
            assert (x is None) == (y is None)
            if x is not None:
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
    # Seeded: the same noise again; another seed, other noise.
    again = rbfnn.simulate(paper_robot, "pid", paper_traj, 3.0, sensing=sensings[0], **kw)
    other = rbfnn.simulate(paper_robot, "pid", paper_traj, 3.0,
                           sensing=rbfnn.Sensing(position_noise=1e-4, seed=9), **kw)  # fmt: skip
    first = rbfnn.simulate(paper_robot, "pid", paper_traj, 3.0, sensing=sensings[0], **kw)
    np.testing.assert_array_equal(again.q_meas, first.q_meas)
    assert not np.allclose(other.q_meas, first.q_meas)


def test_the_ideal_loop_is_bit_for_bit_the_loop_without_them(paper_robot, paper_traj):
    plain = rbfnn.simulate(paper_robot, "rbfnn-o", paper_traj, 2.0)
    ideal = rbfnn.simulate(paper_robot, "rbfnn-o", paper_traj, 2.0, sensing=rbfnn.Sensing(),
                           actuation=rbfnn.Actuation())  # fmt: skip
    np.testing.assert_array_equal(plain.q, ideal.q)
    assert ideal.q_meas is None and ideal.tau_applied is None and "sensing" not in ideal.meta


def test_results_with_the_loop_records_round_trip(paper_robot, paper_traj, tmp_path):
    res = rbfnn.simulate(paper_robot, "pd", paper_traj, 0.5,
                         sensing=rbfnn.Sensing(encoder_counts=4096),
                         actuation=rbfnn.Actuation(delay=2))  # fmt: skip
    back = rbfnn.Result.load(res.save(tmp_path / "r.npz"))
    for key in ("q_meas", "v_meas", "tau_applied"):
        np.testing.assert_array_equal(getattr(back, key), getattr(res, key))
    assert back.meta["sensing"]["encoder_counts"] == 4096.0
    assert back.meta["actuation"]["delay"] == 2


def test_bad_loop_settings_are_named(paper_robot, paper_traj):
    with pytest.raises(ParameterError, match="'sensing' parameter of simulate must be a Sensing"):
        rbfnn.simulate(paper_robot, "pd", paper_traj, 1.0, sensing="noisy")
    with pytest.raises(ParameterError, match="'delay' parameter of Actuation must be shorter"):
        rbfnn.simulate(paper_robot, "pd", paper_traj, 0.01, actuation=rbfnn.Actuation(delay=10))
    with pytest.raises(ParameterError, match="below the Nyquist rate"):
        rbfnn.simulate(paper_robot, "pd", paper_traj, 1.0, control_dt=0.01,
                       sensing=rbfnn.Sensing(velocity="diff:60"))  # fmt: skip
    with pytest.raises(ParameterError, match="has 2 entries for 3 runs"):
        rbfnn.simulate_batch(paper_robot, ["pd"] * 3, paper_traj, 1.0,
                             sensing=[rbfnn.Sensing(delay=1)] * 2)  # fmt: skip


def test_a_profile_value_given_beside_it_replaces_that_one_value():
    from rbfnn.engine.profiles import PROFILES, loop_links

    sensing, actuation = loop_links("industrial", command_delay=2)
    assert sensing.encoder_counts == PROFILES["industrial"]["encoder_counts"]
    assert actuation.delay == 2 and actuation.armature == PROFILES["industrial"]["armature"]
    assert loop_links("ideal") == (None, None)
    assert loop_links("ideal", sensor_delay=0) == (None, None)
    with pytest.raises(ParameterError, match="'profile' setting must be one of ideal"):
        loop_links("lab")


def test_rbfnn_run_takes_a_profile_and_its_overrides(tmp_path, capsys):
    import json

    from rbfnn.cli import main

    argv = ["run", "--robot", "paper_2dof", "--controller", "pd", "--duration", "0.2", "--quiet",
            "--profile", "hobby", "--command-delay", "3", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "Loop (hobby profile): Sensing(encoder_counts=4096.0" in out
    assert "Rotor inertia in the arm (plant and model): 0.012 kg m^2 per joint." in out
    doc = json.loads((tmp_path / "run.json").read_text())
    assert doc["actuation"]["delay"] == 3 and doc["sensing"]["velocity"] == "diff:20"
    assert doc["model_armature"] == [0.012, 0.012]  # the profile's servos, in the arm
    assert doc["config"]["profile"] == "hobby" and doc["config"]["command_delay"] == 3
    res = rbfnn.Result.load(tmp_path / "result.npz")
    assert res.q_meas is not None and res.tau_applied is not None
    bad = ["run", "--robot", "paper_2dof", "--duration", "0.2", "--velocity", "diff:900",
           "--out", str(tmp_path / "b")]  # fmt: skip
    assert main(bad) == 2
    assert "below the Nyquist rate" in capsys.readouterr().err


def test_a_sweep_over_the_loop_batched_and_not(tmp_path):
    from rbfnn.sweep import run_sweep, spec_from_dict

    spec = spec_from_dict({
        "experiment": {"robot": "paper_2dof", "controller": "pid", "duration": 1.0, "rate": 200},
        "grid": {"profile": ["ideal", "industrial"], "position_noise": [0.0, 1e-4]},
    })  # fmt: skip
    one = run_sweep(spec, tmp_path / "one", jobs=1, progress=False, log=lambda s: None)
    both = run_sweep(spec, tmp_path / "both", jobs=1, batch=4, progress=False, log=lambda s: None)
    assert all(r["status"] == "success" for r in one + both)
    for a, b in zip(one, both, strict=True):
        np.testing.assert_allclose(b["metrics"]["MATE"], a["metrics"]["MATE"], rtol=1e-9)
    mates = {(r["config"]["profile"], r["config"]["position_noise"]): r["metrics"]["MATE"][0]
             for r in one}  # fmt: skip
    assert len(set(mates.values())) == 4  # each loop tracks differently


def test_a_known_rotor_inertia_is_in_the_plant_the_model_and_the_gains():
    from rbfnn.experiment import ExperimentConfig, build

    base = build(ExperimentConfig(robot="paper_2dof", controller="pd", duration=1.0))
    known = build(ExperimentConfig(robot="paper_2dof", controller="pd", duration=1.0,
                                   model_armature=[0.05, 0.02]))  # fmt: skip
    np.testing.assert_array_equal(known.robot.model.armature, [0.05, 0.02])
    np.testing.assert_array_equal(known.plant.robot.model.armature, [0.05, 0.02])
    assert not base.robot.model.armature.any()
    base.controller.setup(base.robot, base.trajectory, 1e-3)
    known.controller.setup(known.robot, known.trajectory, 1e-3)
    assert np.all(known.controller.K2_ > base.controller.K2_)  # the inertia rule sees it
    with pytest.raises(ParameterError, match="'model_armature' parameter of ExperimentConfig"):
        build(ExperimentConfig(robot="paper_2dof", model_armature=[0.1, 0.1, 0.1]))
