"""Identification: the regressor against the plant, the fit against a run whose truth is known,
and the files and logs a user hands it."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pinocchio as pin
import pytest

import rbfnn
from rbfnn.engine.plant import friction_torque
from rbfnn.errors import ParameterError
from rbfnn.identification import (
    Identification,
    IdentificationData,
    excitation_condition,
    excitation_reference,
    fit,
    from_csv,
    from_positions,
    parameter_vector,
    regressor,
)
from rbfnn.robots import with_armature


@pytest.fixture(scope="module")
def paper():
    return rbfnn.robots.load("paper_2dof")


@pytest.mark.parametrize("name", ["paper_2dof", "ur5"])
def test_regressor_reproduces_the_plants_torque(name):
    """``Y(q, v, a) theta`` against the plant's own torque: RNEA with ``model.armature``, plus
    what the plant's friction law takes away (``-friction_torque``), on random states."""
    robot = rbfnn.robots.load(name)
    rng = np.random.default_rng(3)
    plant = with_armature(robot, rng.uniform(0.0, 0.1, robot.nv))
    viscous, coulomb, eps = rng.uniform(0, 2, robot.nv), rng.uniform(0, 3, robot.nv), 1e-2
    K = 20
    q = np.array([robot.random_configuration(rng) for _ in range(K)])
    v, a = rng.normal(0, 2, (K, robot.nv)), rng.normal(0, 5, (K, robot.nv))
    v[0, 0] = 1e-3  # inside the Coulomb law's smooth zone
    Y = regressor(robot, q, v, a, coulomb_eps=eps)
    theta = parameter_vector(plant, viscous, coulomb)
    model, data = plant.model, plant.model.createData()
    want = np.array(
        [
            pin.rnea(model, data, q[k], v[k], a[k]) - friction_torque(viscous, coulomb, eps, v[k])
            for k in range(K)
        ]
    )
    got = Y @ theta
    assert np.max(np.abs(got - want)) <= 1e-9 * max(1.0, np.max(np.abs(want)))


def _exact_run(robot, armature, viscous, coulomb, duration=6.0, *, hold_joint=None):
    """A simulated run on the ideal loop whose data are exactly what the discrete plant did.

    The plant integrates ``pin.aba`` by RK4 under a zero-order hold, so the continuous-time
    regressor at sampled states is not exact between ticks; at a tick's instant it is. Each
    sample is the plant's true state at tick ``k``, the torque held from that tick (``tau_fb +
    tau_ff``, no delay), and the acceleration the plant itself has at that instant under that
    torque: ``pin.aba`` of the plant's model (armature included) at ``(q_k, v_k)`` with the
    held torque plus the plant's own friction law. ``tau = Y(q_k, v_k, a_k) theta`` then holds
    to rounding, and the fit must give ``theta`` back.
    """
    truth = with_armature(robot, armature)
    plant = rbfnn.Plant(truth, viscous=viscous, coulomb=coulomb)
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, period=3.0, harmonics=3, seed=2)
    if hold_joint is not None:  # a joint that the reference keeps still
        traj.sin_coeffs[:, hold_joint] = 0.0
        traj.cos_coeffs[:, hold_joint] = 0.0
    res = rbfnn.simulate(robot, "pd", traj, duration, plant=plant)
    tau = res.tau_fb + res.tau_ff
    m, d = truth.model, truth.model.createData()
    acc = np.array(
        [
            pin.aba(m, d, q, v, u + friction_torque(plant.viscous, plant.coulomb, 1e-2, v))
            for q, v, u in zip(res.q, res.v, tau, strict=True)
        ]
    )
    return IdentificationData(res.t, res.q, res.v, acc, tau, source={"kind": "states"})


def test_noiseless_run_recovers_the_truth(paper):
    truth = {"armature": [0.05, 0.02], "viscous": [0.5, 0.3], "coulomb": [1.0, 0.4]}
    data = _exact_run(paper, np.array(truth["armature"]), truth["viscous"], truth["coulomb"])
    ident = fit(paper, data)
    for name, want in truth.items():
        np.testing.assert_allclose(ident.value(name), want, rtol=1e-4)
        assert ident.excited[name].all()
        assert np.all(np.isfinite(ident.std(name)))


def test_a_joint_held_still_is_not_excited_and_keeps_its_prior(paper):
    declared = with_armature(paper, np.array([0.0, 0.03]))
    data = _exact_run(paper, np.array([0.05, 0.03]), 0.5, 1.0, hold_joint=1)
    with pytest.warns(UserWarning, match=r"do not excite the armature of joint2.*kept at 0.03"):
        ident = fit(declared, data)
    assert not ident.excited["armature"][1]
    assert ident.armature[1] == pytest.approx(0.03)  # the declared prior
    assert ident.viscous[1] == 0.0 and ident.coulomb[1] == 0.0
    np.testing.assert_allclose(ident.armature[0], 0.05, rtol=1e-3)


def test_filtered_positions_on_uneven_times(paper):
    """Positions and a torque sampled unevenly: resampled, filtered, differenced."""
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 20, 18000))
    w = 2 * np.pi / 4

    def acc(t):
        return np.column_stack([-(w**2) * np.sin(w * t), -0.5 * (2 * w) ** 2 * np.cos(2 * w * t)])

    x = np.column_stack([np.sin(w * t), 0.5 * np.cos(2 * w * t)])
    data = from_positions(paper, t, x, acc(t), cutoff=5.0)  # the torque: the acceleration
    want = acc(data.t)
    assert np.max(np.abs(data.a - want)) < 1e-2 * np.max(np.abs(want))
    np.testing.assert_allclose(data.tau, want, atol=1e-2 * np.max(np.abs(want)))


def test_csv_whose_columns_are_not_the_arms_is_one_line(paper, tmp_path):
    f = tmp_path / "log.csv"
    f.write_text("t,joint1,elbow,tau_joint1,tau_joint2\n0,0,0,0,0\n0.001,0,0,0,0\n")
    with pytest.raises(ParameterError, match=r"missing joint2; not the arm's: elbow\)") as err:
        from_csv(f, paper)
    assert "\n" not in str(err.value)


def test_csv_log_round_trip(paper, tmp_path):
    data = _exact_run(paper, np.array([0.05, 0.02]), 0.5, 1.0, duration=12.0)
    f = tmp_path / "log.csv"
    cols = np.column_stack([data.t, paper.angles(data.q), data.tau])
    header = "t,joint1,joint2,tau_joint1,tau_joint2"
    np.savetxt(f, cols, delimiter=",", header=header, comments="")
    ident = fit(paper, from_csv(f, paper, torque_delay=0.5e-3))
    np.testing.assert_allclose(ident.armature, [0.05, 0.02], rtol=0.05)
    np.testing.assert_allclose(ident.viscous, [0.5, 0.5], rtol=0.05)


def test_model_file_round_trip_and_apply(paper, tmp_path):
    data = _exact_run(paper, np.array([0.05, 0.02]), 0.5, 1.0)
    ident = fit(paper, data)
    path = ident.save(tmp_path / "m.json")
    doc = json.loads(path.read_text())
    assert set(doc["joints"]) == {"joint1", "joint2"}
    assert {"armature", "viscous", "coulomb", "armature_std", "viscous_std", "coulomb_std"} <= set(
        doc["joints"]["joint1"]
    )
    back = Identification.load(path, paper)
    # The file's armature is the joint's whole rotor inertia: it replaces a declared one.
    declared = with_armature(paper, np.array([0.5, 0.5]))
    arm = back.apply(declared)
    np.testing.assert_allclose(arm.model.armature, ident.armature)
    np.testing.assert_allclose(declared.model.armature, [0.5, 0.5])  # left as it was


def test_controllers_know_the_identified_dry_friction_not_the_plants(paper, tmp_path):
    """The plant's --coulomb acts unknown; a model file's Coulomb friction is what the
    controllers are told (Controller.setup(friction=...), through Plant.dry_friction)."""
    from rbfnn.experiment import ExperimentConfig, build

    data = _exact_run(paper, np.array([0.05, 0.02]), 0.5, 1.0)
    path = fit(paper, data).save(tmp_path / "m.json")
    plain = build(ExperimentConfig(robot="paper_2dof", coulomb=1.0, duration=1.0))
    assert plain.plant.dry_friction is None
    told = build(ExperimentConfig(robot="paper_2dof", coulomb=1.0, duration=1.0, model=str(path)))
    np.testing.assert_allclose(told.plant.dry_friction, [1.0, 1.0], rtol=1e-4)
    np.testing.assert_allclose(told.plant.coulomb, [1.0, 1.0])  # the plant's own, acting


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{not json", r"is not JSON"),
        ('{"joints": []}', r"has no 'joints' object"),
        ('{"joints": {"joint1": {"armature": -1, "viscous": 0, "coulomb": 0}}}', r"armature = -1"),
        ('{"joints": {"joint1": {"armature": 0.1, "viscous": "x", "coulomb": 0}}}', r"viscous"),
    ],
)
def test_malformed_model_file_is_a_clear_error(tmp_path, text, match):
    f = tmp_path / "bad.json"
    f.write_text(text)
    with pytest.raises(ParameterError, match=match) as err:
        Identification.load(f)
    assert str(f) in str(err.value) and "\n" not in str(err.value)


def test_model_file_of_another_arm(paper, tmp_path):
    f = tmp_path / "m.json"
    entry = {"armature": 0.1, "viscous": 0, "coulomb": 0}
    f.write_text(json.dumps({"joints": {"shoulder": entry}}))
    with pytest.raises(ParameterError, match=r"missing joint1, joint2; not joints of the arm: sho"):
        Identification.load(f, paper)


def test_excitation_within_limits_and_conditioned(paper):
    traj = excitation_reference(paper, candidates=4)
    rbfnn.trajectories.check_limits(traj, paper, margin=0.1)
    assert excitation_condition(paper, traj) < 20
    assert np.isfinite(excitation_condition(paper, traj, links=True))


def _exact_data(res, truth, every: int) -> IdentificationData:
    """Every ``every``-th tick of a frictionless run: its state, the torque held from it, and
    the acceleration the plant ``truth`` has there under that torque (``pin.aba``)."""
    tau = res.tau_fb + res.tau_ff
    m, d = truth.model, truth.model.createData()
    acc = np.array([pin.aba(m, d, q, v, u) for q, v, u in zip(res.q, res.v, tau, strict=True)])
    rows = slice(None, None, every)
    return IdentificationData(res.t[rows], res.q[rows], res.v[rows], acc[rows], tau[rows])


def test_links_fit_absorbs_a_payload(paper):
    """With the links fitted, a mass at the tool that the URDF lacks is taken up by the links'
    parameters (the paper arm's mass alone is not identifiable, its combinations are): the
    identified arm predicts the torque where the URDF cannot, and stays physical."""
    heavy = rbfnn.robots.with_payload(paper, 1.0)
    plant = rbfnn.Plant(heavy)
    traj = excitation_reference(paper, candidates=2)
    res = rbfnn.simulate(paper, "mbff", traj, 3.0, plant=plant)
    data = _exact_data(res, heavy, every=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ident = fit(paper, data, links=True)
    arm = ident.apply(paper)

    def rms(robot):
        return np.sqrt(np.mean((robot.rnea_batch(data.q, data.v, data.a) - data.tau) ** 2))

    assert rms(arm) < 0.05 * rms(paper)
    assert np.all(ident.armature >= 0) and np.all(ident.viscous >= 0)
    for i in range(1, arm.model.njoints):
        J = arm.model.inertias[i].toPseudoInertia().toMatrix()
        assert np.linalg.eigvalsh(J).min() > 0  # physically consistent


def test_payload_fit_tells_a_payload_from_rotor_inertia():
    """UR5 with 1 kg at its tool and 0.05 kg m^2 of rotor on every joint, exact data: with the
    links held, the payload's torque comes out as rotor; with the tool body fitted beside the
    joints, the rotor and the payload each come back."""
    from rbfnn.identification import fit_payload

    robot = rbfnn.robots.load("ur5")
    rotor = np.full(robot.nv, 0.05)
    truth = with_armature(rbfnn.robots.with_payload(robot, 1.0), rotor)
    plant = rbfnn.Plant(truth)
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, period=2.0, harmonics=3, seed=1)
    res = rbfnn.simulate(robot, "pd", traj, 2.0, plant=plant)
    data = _exact_data(res, truth, every=4)
    held = fit(robot, data, warn=False)
    assert np.max(np.abs(held.armature - rotor)) > 0.02  # the payload lumped into the rotors
    tool = fit_payload(robot, data, held)
    np.testing.assert_allclose(tool.armature, rotor, atol=2e-3)
    assert tool.mass == pytest.approx(1.0, abs=1e-2)
    assert np.all(tool.armature_std < 1e-2) and tool.mass_std < 1e-2

    # Each joint's inertia beyond the URDF's links at the data's peak: the true arm's peak
    # diagonal (CRBA, rotor and payload) less the URDF's.
    def peak(arm):
        dd = arm.model.createData()
        return np.max([np.diag(pin.crba(arm.model, dd, x)) for x in data.q], axis=0)

    np.testing.assert_allclose(tool.joint, peak(truth) - peak(robot), atol=3e-3)


def test_the_guard_takes_the_tool_fit_only_where_the_data_show_a_payload():
    """UR5, exact data, 0.05 kg m^2 of rotor on every joint: with 1 kg at the tool as well,
    the tool fit explains the torques far better than the links held, and the payload is shown;
    without it, both explain them, and the links-held fit (the exact model then) stands."""
    from rbfnn.engine.response import payload_shown
    from rbfnn.identification import fit_payload

    robot = rbfnn.robots.load("ur5")
    rotor = np.full(robot.nv, 0.05)
    traj = rbfnn.trajectories.FourierTrajectory.random(robot, period=2.0, harmonics=3, seed=1)
    shown = []
    for payload in (1.0, 0.0):
        truth = with_armature(rbfnn.robots.with_payload(robot, payload), rotor)
        res = rbfnn.simulate(robot, "pd", traj, 2.0, plant=rbfnn.Plant(truth))
        data = _exact_data(res, truth, every=4)
        held = fit(robot, data, warn=False)
        tool = fit_payload(robot, data, held)
        shown.append(payload_shown(held.residual, tool.residual, held.excited["armature"]))
        if payload == 0.0:
            np.testing.assert_allclose(held.armature, rotor, atol=1e-4)
    assert shown == [True, False]


def test_cli_identify_then_run_with_the_model(tmp_path, capsys):
    """``rbfnn identify`` on the industrial loop, then ``rbfnn run --model`` with its file."""
    from rbfnn.cli import main

    out = tmp_path / "arm.json"
    loop = ["--profile", "industrial", "--friction", "0.5", "--coulomb", "1"]
    argv = ["identify", "--robot", "paper_2dof", "--duration", "20", *loop, "--quiet"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "condition number" in printed and "joint2" in printed
    ident = Identification.load(out)
    np.testing.assert_allclose(ident.armature, 0.02, rtol=0.05)  # the profile's rotor
    np.testing.assert_allclose(ident.viscous, 0.5, rtol=0.05)
    np.testing.assert_allclose(ident.coulomb, 1.0, rtol=0.05)
    assert ident.source["kind"] == "excitation" and ident.source["profile"] == "industrial"
    run = tmp_path / "run"
    argv = ["run", "--robot", "paper_2dof", "--controller", "pd", "--duration", "0.5", *loop]
    assert main([*argv, "--model", str(out), "--out", str(run), "--quiet"]) == 0
    assert "Model of the controllers" in capsys.readouterr().out
    doc = json.loads((run / "run.json").read_text())
    assert doc["identified"]["file"] == str(out)
    assert doc["config"]["model"] == str(out)
    assert doc["model_armature"] == [0.0, 0.0]  # the plant's own arm: no declared rotor


def test_cli_takes_no_abbreviation(tmp_path, capsys):
    """``--model 0.02`` is the model file ``0.02``, not ``--model-armature 0.02``."""
    from rbfnn.cli import main

    argv = ["run", "--robot", "paper_2dof", "--duration", "0.1", "--out", str(tmp_path)]
    assert main([*argv, "--model", "0.02"]) == 2
    assert "0.02: no such file (an identification" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main([*argv, "--model-arm", "0.02"])
    assert stop.value.code == 2
    assert "unrecognized arguments: --model-arm" in capsys.readouterr().err


def test_cli_log_with_wrong_columns(paper, tmp_path, capsys):
    from rbfnn.cli import main

    f = tmp_path / "log.csv"
    f.write_text("t,joint1,joint2,tau_joint1,torque2\n0,0,0,0,0\n")
    assert main(["identify", "--robot", "paper_2dof", "--log", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "missing tau_joint2" in err and "not the arm's: torque2" in err


def test_cli_holds_out_the_end_of_a_log(paper, tmp_path, capsys):
    """--holdout F fits the first 1 - F of a log in time and judges the rest: on a run whose
    rotor and friction the URDF lacks, the fit predicts the held-out torques far better."""
    from rbfnn.cli import main

    data = _exact_run(paper, np.array([0.05, 0.02]), 0.5, 1.0, duration=12.0)
    f = tmp_path / "log.csv"
    cols = np.column_stack([data.t, paper.angles(data.q), data.tau])
    np.savetxt(f, cols, delimiter=",", header="t,joint1,joint2,tau_joint1,tau_joint2",
               comments="")  # fmt: skip
    out = tmp_path / "m.json"
    argv = ["identify", "--robot", "paper_2dof", "--log", str(f), "--torque-delay", "0.0005"]
    assert main([*argv, "--holdout", "0.3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "identified from the first 70%" in text and "Held out, the last 30%" in text
    ratio = float(text.split("predicts them ")[1].split(" times")[0])
    assert ratio > 10
    assert main(["identify", "--robot", "paper_2dof", "--holdout", "0.3"]) == 2
    assert "'--holdout' option holds out the end of a log" in capsys.readouterr().err


def test_a_joint_whose_command_saturated_tells_the_guard_nothing():
    from rbfnn.engine.response import saturated

    tau = np.array([[0.2, -3.0, 1.0, 5.0], [0.4, 1.0, -2.0, 0.0]])
    lim = np.array([0.5, 3.0, np.inf, 0.0])  # an infinite or zero limit bounds nothing
    np.testing.assert_array_equal(saturated(lim, tau), [False, True, False, False])
