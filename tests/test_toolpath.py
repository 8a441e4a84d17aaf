"""Tool paths in Cartesian space: the IK reference against forward kinematics, and its errors."""

from __future__ import annotations

import numpy as np
import pytest

from rbfnn.cli import main
from rbfnn.errors import ParameterError, TrajectoryError
from rbfnn.experiment import ExperimentConfig, build_robot, build_trajectory
from rbfnn.robots import load
from rbfnn.trajectories.toolpath import (
    ToolPath,
    frame_positions,
    start_configuration,
    tool_reference,
)


@pytest.fixture(scope="module")
def ur5():
    return load("ur5")


@pytest.mark.parametrize("shape", ["circle", "eight"])
def test_the_reference_traces_the_path_and_closes_smoothly(ur5, shape):
    q0 = start_configuration(ur5)
    center = frame_positions(ur5, q0[None])[0]
    ref = tool_reference(ur5, ToolPath(shape, tuple(center), 0.1, 4.0), q0=q0)
    # Every control tick of a period, by forward kinematics of q_d.
    t = np.arange(4000) * 1e-3
    q = ref.evaluate(t)[0]
    tool = frame_positions(ur5, q)
    assert np.max(np.linalg.norm(tool - ref.path.position(t), axis=1)) < 1e-6
    # The path itself, written out: a circle of radius 0.1 about the centre in the x-y plane.
    if shape == "circle":
        np.testing.assert_allclose(np.linalg.norm(tool[:, :2] - center[:2], axis=1), 0.1,
                                   atol=1e-6)  # fmt: skip
        np.testing.assert_allclose(tool[:, 2], center[2], atol=1e-6)
    # Position, velocity and acceleration are continuous across the period's end.
    eps = 1e-9
    before, after = ref.evaluate([4.0 - eps]), ref.evaluate([eps])
    for k, tol in enumerate((1e-6, 1e-6, 1e-5)):
        np.testing.assert_allclose(before[k], after[k], atol=tol)
    # The velocity is the derivative of the position (the spline's, not a second guess).
    h = 1e-5
    fd = (ref.evaluate([1.0 + h])[0] - ref.evaluate([1.0 - h])[0]) / (2 * h)
    np.testing.assert_allclose(ref.evaluate([1.0])[1], fd, atol=1e-6)


def test_a_path_out_of_reach_says_where(ur5):
    far = ToolPath("circle", (3.0, 0.0, 0.5), 0.1, 4.0)
    with pytest.raises(TrajectoryError, match=r"out of reach .* at t = 0 s .* mm away"):
        tool_reference(ur5, far)
    with pytest.raises(ParameterError, match="has no frame 'nowhere'"):
        tool_reference(ur5, far, frame="nowhere")
    with pytest.raises(ParameterError, match="'radius' parameter of the tool path"):
        ToolPath("circle", (0.4, 0.0, 0.3), -1.0, 4.0)


def test_the_cli_runs_a_circle_and_refuses_one_out_of_reach(tmp_path, capsys):
    assert main(["run", "--robot", "ur5", "--trajectory", "circle", "--period", "4",
                 "--duration", "4", "--quiet", "--out", str(tmp_path)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "Tool (tool0):" in out and "mm at most from its circle" in out
    import json

    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["tool_error_mm"] > 0 and metrics["reference_path_error_mm"] < 1e-3
    run = json.loads((tmp_path / "run.json").read_text())
    config = ExperimentConfig.from_dict(run["config"])  # enough to rebuild the reference
    robot = build_robot(config)
    ref = build_trajectory(config, robot)
    assert ref.path.shape == "circle" and ref.period == 4.0
    code = main(["run", "--robot", "ur5", "--trajectory", "circle", "--center", "3,0,0.5",
                 "--duration", "1", "--quiet", "--out", str(tmp_path / "far")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "out of reach" in err
    with pytest.raises(SystemExit) as exit_:
        main(["run", "--robot", "ur5", "--center", "1,2"])
    assert exit_.value.code == 2
    assert "expected X,Y,Z" in capsys.readouterr().err


def test_waypoint_files_joint_and_tool(ur5, tmp_path):
    from rbfnn.trajectories.waypoints import read_waypoints, waypoint_reference

    names = [ur5.velocity_joint(i) for i in range(ur5.nv)]
    W = np.array([[0, -1.2, 1.2, -1.5, -1.5, 0], [0.5, -1.0, 1.0, -1.5, -1.5, 0.3],
                  [0.2, -1.4, 1.5, -1.2, -1.5, 0.0]])  # fmt: skip
    joint = tmp_path / "joint.csv"
    rows = ["t," + ",".join(names[::-1])]  # any column order
    rows += [",".join(str(x) for x in (t, *w[::-1])) for t, w in zip((0, 1.5, 3), W, strict=True)]
    joint.write_text("\n".join(rows) + "\n")
    ref = waypoint_reference(ur5, joint, period=4.5)
    np.testing.assert_allclose(ref.evaluate([0.0, 1.5, 3.0, 4.5])[0], np.vstack([W, W[:1]]),
                               atol=1e-12)  # fmt: skip
    # Tool points timed by a speed: each point reached after its share of the closed polygon.
    P = np.array([[0.45, 0.1, 0.4], [0.45, -0.1, 0.4], [0.35, -0.1, 0.3], [0.35, 0.1, 0.3]])
    tool = tmp_path / "tool.csv"
    tool.write_text("x,y,z\n" + "\n".join(",".join(map(str, p)) for p in P) + "\n")
    kind, points, times = read_waypoints(tool, ur5)
    assert kind == "tool" and times is None
    np.testing.assert_array_equal(points, P)
    ref = waypoint_reference(ur5, tool, period=1.0, speed=0.2)
    legs = np.linalg.norm(np.diff(np.vstack([P, P[:1]]), axis=0), axis=1)
    assert ref.period == pytest.approx(legs.sum() / 0.2)
    reached = np.concatenate([[0.0], np.cumsum(legs)[:-1]]) / 0.2
    np.testing.assert_allclose(frame_positions(ur5, ref.evaluate(reached)[0]), P, atol=1e-6)
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n0,1\n1,0\n")
    with pytest.raises(ParameterError, match=r"bad\.csv: the header must be .* x,y,z"):
        read_waypoints(bad, ur5)
    assert main(["run", "--robot", "ur5", "--trajectory", "path", "--points", str(bad),
                 "--quiet", "--out", str(tmp_path / "o")]) == 2  # fmt: skip


def test_a_held_orientation_and_a_given_start(tmp_path):
    from rbfnn.trajectories.toolpath import frame_rotations, path_reference

    panda = load("panda")
    ref = path_reference(panda, "eight", 0.08, 4.0, orientation="hold")
    t = np.linspace(0.0, 4.0, 800, endpoint=False)
    q = ref.evaluate(t)[0]
    R = frame_rotations(panda, q, ref.frame)
    # The frame keeps the start's orientation (angle of R_start^T R below 1e-6 rad).
    cos = (np.einsum("ij,kij->k", ref.rotation, R) - 1.0) / 2.0
    assert np.max(np.arccos(np.clip(cos, -1.0, 1.0))) < 1e-6
    assert np.max(np.linalg.norm(frame_positions(panda, q, ref.frame)
                                 - ref.path.position(t), axis=1)) < 1e-6  # fmt: skip
    # A 5-joint arm cannot hold a full orientation along a path: one error line.
    with pytest.raises(TrajectoryError, match="with the frame's orientation held"):
        path_reference(load("so101"), "circle", 0.05, 4.0, orientation="hold")
    # A start given on the command line is the start the IK pulls towards.
    start = [0.0, -1.3, 1.3, -1.6, -1.5, 0.2]
    assert main(["run", "--robot", "ur5", "--trajectory", "circle", "--radius", "0.05",
                 "--start", ",".join(map(str, start)), "--duration", "0.5", "--quiet",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    config = ExperimentConfig(robot="ur5", trajectory="circle", radius=0.05, start=start)
    ref = build_trajectory(config, build_robot(config))
    np.testing.assert_array_equal(ref.q0, start)
    assert main(["run", "--robot", "ur5", "--trajectory", "circle", "--start", "0,1",
                 "--quiet", "--out", str(tmp_path / "bad")]) == 2  # fmt: skip


def test_defaults_that_fit_any_arm():
    """A planar arm draws its circle in its own plane; a small arm gets a smaller one; a URDF
    that names a link and a joint alike still finds its tool frame."""
    from rbfnn.trajectories.toolpath import chain_length, default_size, path_plane

    paper = load("paper_2dof")
    config = ExperimentConfig(robot="paper_2dof", trajectory="circle")
    ref = build_trajectory(config, paper)
    u, v = np.asarray(ref.path.u), np.asarray(ref.path.v)
    normal = np.cross(u, v)
    assert abs(normal[1]) == pytest.approx(1.0)  # the arm moves in x-z: the circle does too
    t = np.linspace(0.0, ref.period, 500, endpoint=False)
    tool = frame_positions(paper, ref.evaluate(t)[0], ref.frame)
    assert np.max(np.linalg.norm(tool - ref.path.position(t), axis=1)) < 1e-6
    assert path_plane(load("ur5"), np.zeros(6)) == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    # 0.1 m, at most 0.15 times the chain from the base to the tool.
    assert default_size(load("ur5")) == 0.1
    small = load("asr_twodof")
    assert default_size(small) == pytest.approx(0.15 * chain_length(small))
    assert default_size(small) < 0.05
    so100 = load("so100")  # its link and joint "gripper" share a name
    ref = build_trajectory(ExperimentConfig(robot="so100", trajectory="eight"), so100)
    assert ref.path_error < 1e-6
