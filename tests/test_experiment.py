"""Experiments from plain configuration, the default rules, and rbfnn run / robots / nodes."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rbfnn
from rbfnn.cli import main
from rbfnn.defaults import (
    closed_loop_rate,
    default_gains,
    default_gamma,
    default_sigma,
    default_w0,
)
from rbfnn.errors import ParameterError
from rbfnn.experiment import ExperimentConfig, build

FAST = {"n_init": 1}  # one K-means restart keeps these tests fast


def test_default_gains_keep_the_sampled_loop_stable(paper_robot, paper_traj):
    # The paper arm is nearly decoupled: the bandwidth is not capped.
    K1, K2 = default_gains(paper_robot, paper_traj, 1e-3)
    M = np.max(
        [
            np.diag(paper_robot.mass_matrix(q))
            for q in paper_traj.evaluate(np.linspace(0, paper_traj.period, 64, endpoint=False))[0]
        ],
        axis=0,
    )
    np.testing.assert_allclose(K2, 50.0 * M, rtol=1e-12)
    np.testing.assert_allclose(K1, 10.0)
    # A 12-joint chain without its gearboxes' armature is strongly coupled: the cap holds its
    # fastest mode at a dt = 0.5.
    from rbfnn.robots import chain
    from rbfnn.trajectories import FourierTrajectory

    bare = chain(12, gear_ratio=0)
    traj = FourierTrajectory.random(bare)
    K2c = default_gains(bare, traj, 1e-3)[1]
    assert closed_loop_rate(bare, traj, K2c) * 1e-3 == pytest.approx(0.5, rel=1e-9)
    # ... by lowering only the joints of the fast modes: the distal joints keep the bandwidth.
    D = np.max(
        [
            np.diag(bare.mass_matrix(q))
            for q in traj.evaluate(np.linspace(0, traj.period, 64, endpoint=False))[0]
        ],
        axis=0,
    )
    assert np.all(K2c <= 50 * D * (1 + 1e-12)) and K2c[-1] == pytest.approx(50 * D[-1], rel=0.01)
    # A slower controller gets lower gains, within the same bound.
    _, K2s = default_gains(bare, traj, 1e-2)
    assert np.all(K2s < K2c)
    assert closed_loop_rate(bare, traj, K2s) * 1e-2 <= 0.5 * (1 + 1e-9)
    # With the armature (the default chain) the same reference needs no cap at 1 kHz.
    geared = chain(12)
    K2g = default_gains(geared, traj, 1e-3)[1]
    assert closed_loop_rate(geared, traj, K2g) * 1e-3 < 0.5


def test_default_gamma_w0_sigma():
    np.testing.assert_allclose(default_gamma(np.array([3.0, 1.8]), rate=2.0), [6.0, 3.6])
    c = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    assert default_sigma(c) == pytest.approx(1.0)  # nearest distances 1, 1, 2 -> median 1
    assert default_sigma(c[:1]) == 1.0


def test_default_w0_sits_above_the_weights_the_task_needs(paper_robot, paper_traj):
    w0 = default_w0(paper_robot, paper_traj, 20)
    t = np.linspace(0, paper_traj.period, 64, endpoint=False)
    q, v, a = paper_traj.evaluate(t)
    tau = np.abs(paper_robot.rnea_batch(q, v, a)).max()
    assert w0 == pytest.approx(10 * np.sqrt(20) * tau)


def test_config_round_trip_and_errors():
    cfg = ExperimentConfig(robot="ur5", controller="mbff", payload=1.0, viscous=[0.5] * 6)
    assert ExperimentConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(ParameterError, match="no setting"):
        ExperimentConfig.from_dict({"robbot": "ur5"})
    with pytest.raises(ParameterError, match="'controller' parameter of ExperimentConfig"):
        ExperimentConfig(controller="nn")
    with pytest.raises(ParameterError, match="'rate' parameter of ExperimentConfig"):
        ExperimentConfig(rate=-1)


def test_unknown_dynamics_live_in_the_plant_only():
    cfg = ExperimentConfig(
        robot="ur5",
        controller="mbff",
        duration=0.05,
        viscous=0.5,
        payload=1.0,
        nominal_scale=1.2,
    )
    exp = build(cfg)
    mass = sum(i.mass for i in exp.robot.model.inertias[1:])  # moving bodies
    assert sum(i.mass for i in exp.plant.robot.model.inertias[1:]) == pytest.approx(mass + 1.0)
    np.testing.assert_allclose(exp.plant.viscous, 0.5)
    assert exp.controller.model is exp.nominal
    assert sum(i.mass for i in exp.nominal.model.inertias[1:]) == pytest.approx(1.2 * mass)
    # Feedforward comes from the nominal model: 1.2 times the URDF's torque.
    res = exp.run()
    q, v, a = res.q_des[:3], res.v_des[:3], res.a_des[:3]
    np.testing.assert_allclose(res.tau_ff[:3], 1.2 * exp.robot.rnea_batch(q, v, a), rtol=1e-9)
    # Controllers without a model ignore the perturbation.
    assert "model" not in build(cfg.replace(controller="pd")).controller.params()


def test_paper_arm_gets_the_paper_reference():
    exp = build(ExperimentConfig(robot="paper_2dof", controller="pd", duration=1.0))
    assert repr(exp.trajectory) == repr(rbfnn.trajectories.paper_trajectory())
    with pytest.raises(ParameterError, match="paper's reference has 2 joints"):
        build(ExperimentConfig(robot="ur5", trajectory="paper"))


def test_rbfnn_learns_on_a_generated_arm():
    """Short, but long enough that RBFNN-O is well below PD on a 4-joint chain."""
    base = ExperimentConfig(robot="chain4", duration=40.0, period=2.0, harmonics=2, params=FAST)
    pd = build(base.replace(controller="pd", params={}))
    net = build(base.replace(controller="rbfnn-o", params={**FAST, "m": 20}))
    e_pd = max(pd.metrics(pd.run())["MATE"])
    e_net = max(net.metrics(net.run())["MATE"])
    assert e_net < e_pd / 10


def test_cli_run_writes_result_and_metrics(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "run", "--robot", "chain3", "--controller", "rbfnn-o", "--duration", "0.5",
            "--rate", "500", "--param", "n_init=1", "--m", "8", "--friction", "0.1",
            "--payload", "0.2", "--out", str(out), "--quiet",
        ]
    )  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    assert "joint1" in text and "MATE (rad)" in text
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc) == {"robot", "controller", "nv", "MATE", "MAAE", "RMS", "period_s",
                        "MATE_by_period", "trend", "clearance"}  # fmt: skip
    assert doc["MATE_by_period"] == [] and doc["trend"]["state"] == "short"  # 0.5 s < a period
    # A generated chain has no floor; its links are checked against each other.
    assert doc["clearance"]["reference"]["floor"] is None
    assert doc["clearance"]["path"]["samples"] >= 1
    assert doc["robot"] == "chain3" and doc["controller"] == "rbfnn-o" and doc["nv"] == 3
    assert all(len(doc[k]) == 3 for k in ("MATE", "MAAE", "RMS"))
    res = rbfnn.Result.load(out / "result.npz")
    assert len(res) == 250 and res.meta["experiment"]["payload"] == 0.2
    # The printed figures are the saved ones, over the last period (the whole 0.5 s run).
    np.testing.assert_allclose(doc["MATE"], res.metrics()["MATE"])
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "success" and run["config"]["params"] == {"n_init": 1, "m": 8}


def test_cli_errors_are_one_line(tmp_path, capsys):
    floating = tmp_path / "f.urdf"
    floating.write_text(
        '<robot name="f"><link name="world"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="free" type="floating"><parent link="world"/><child link="b"/></joint>'
        "</robot>"
    )
    for argv, pattern in (
        (["run", "--robot", str(floating)], "joint 'free'.*fixed-base"),
        (["run", "--robot", "nope"], "known robot name"),
        (["nodes", "--robot", "chain2", "--m", "100000"], "'m' parameter"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("rbfnn: error:")
        assert __import__("re").search(pattern, err), err


def test_cli_robots_lists_the_arms(capsys):
    assert main(["robots", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = {r["name"]: r for r in doc["robots"]}
    assert rows["kinova"]["nv"] == 6 and rows["kinova"]["nq"] == 9
    assert rows["panda"]["nv"] == 7 and rows["panda"]["locked"] == 2
    assert rows["ur5"]["file"] == "ur_description/urdf/ur5_robot.urdf"
    assert main(["robots"]) == 0
    assert "baxter_left" in capsys.readouterr().out


def test_cli_nodes_compares_kmeans_with_a_lattice(tmp_path, capsys):
    out = tmp_path / "nodes.json"
    argv = ["nodes", "--robot", "paper_2dof", "--m", "6,12", "--n-init", "1", "--rate", "100"]
    assert main([*argv, "--samples", "512", "--json", str(out)]) == 0
    assert "PE level" in capsys.readouterr().out
    rows = json.loads(out.read_text())["rows"]
    assert [r["kind"] for r in rows] == ["kmeans", "lattice", "random", "lhs"] * 2
    for km, lat, rnd, lhs in zip(rows[::4], rows[1::4], rows[2::4], rows[3::4], strict=True):
        assert lat["m"] >= km["m"] == rnd["m"] == lhs["m"] and km["pe_level"] > lat["pe_level"]
        for r in (km, lat, rnd, lhs):  # the best width of the sweep is no worse than the rule's
            assert r["best_floor_horizon"] <= max(r["floor_horizon"]) * (1 + 1e-12)
            assert all(f >= 0 for f in r["floor"]) and len(r["residual"]) == 2


def test_bad_controller_parameters_from_a_config(tmp_path, capsys):
    with pytest.raises(ParameterError, match=r"has no parameter\(s\) 'foo'; its parameters are"):
        build(ExperimentConfig(robot="paper_2dof", controller="rbfnn-o", params={"foo": 1}))
    for argv, pattern in (
        (["--controller", "mbff", "--param", "model=x"], r"'model' parameter of MBFF.*Got 'x'"),
        (["--controller", "pd", "--param", "foo=1"], r"'pd' has no parameter\(s\) 'foo'.*K1, K2"),
    ):
        args = ["run", "--robot", "paper_2dof", "--duration", "0.1", "--quiet"]
        assert main([*args, "--out", str(tmp_path / "r"), *argv]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and __import__("re").search(pattern, err), err


def test_run_json_records_the_resolved_gains(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "--robot", "paper_2dof", "--controller", "pid", "--duration", "0.1"]
    assert main([*args, "--rate", "100", "--out", str(out), "--quiet"]) == 0
    ctrl = json.loads((out / "run.json").read_text())["controller"]
    assert ctrl["K1"] == ctrl["K2"] == "auto"
    assert len(ctrl["K1_"]) == len(ctrl["K2_"]) == len(ctrl["KI_"]) == 2
    assert all(k > 0 for k in ctrl["K2_"])


def test_result_load_names_the_real_cause(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x93NUMPY no, not really" * 10)
    with pytest.raises(
        ParameterError, match=r"not a readable rbfnn result file .not a \.npz archive"
    ) as e:
        rbfnn.Result.load(junk)
    assert "allow_pickle" not in str(e.value)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ParameterError, match=r"not a readable rbfnn result file .no header_json"):
        rbfnn.Result.load(other)
    with pytest.raises(ParameterError, match=r"is a directory; expected a \.npz"):
        rbfnn.Result.load(tmp_path)


def test_the_metrics_window_is_what_the_metrics_cover(paper_traj):
    """``window_s`` of run.json and the metrics come from one rule: a period, or every tick."""
    T = paper_traj.period
    for duration, full in ((1.5 * T, True), (0.5 * T, False)):
        exp = build(ExperimentConfig(robot="paper_2dof", controller="pd", duration=duration,
                                     rate=200))  # fmt: skip
        res = exp.run()
        span, is_full = exp.metrics_window(res)
        inside = res.t >= res.t[-1] - span - 1e-9
        assert is_full is full
        assert inside.sum() == (int(np.floor(T * 200 + 1e-9)) + 1 if full else len(res))
        np.testing.assert_array_equal(exp.metrics(res)["MATE"], np.abs(res.e[inside]).max(axis=0))
