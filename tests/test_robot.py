"""The Robot wrapper: Pinocchio on the paper arm against the closed-form dynamics."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import rbfnn
from rbfnn.errors import URDFError

# Closed-form model of the paper arm (PUBLISHED_PROCEDURE.md, "The arm"), written out here so the
# check is independent of Pinocchio and of the URDF.
M1, M2, L1, L2, G0 = 2.0, 0.85, 0.35, 0.31, 9.81
LC1, LC2 = L1 / 2, L2 / 2
I1, I2 = M1 * L1**2 / 4, M2 * L2**2 / 4
P1 = M1 * LC1**2 + M2 * L1**2 + I1
P2 = M2 * LC2**2 + I2
P3 = M2 * L1 * LC2
P4 = M1 * LC1 + M2 * L1
P5 = M2 * LC2


def closed_form(q, v):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[P1 + P2 + 2 * P3 * c2, P2 + P3 * c2], [P2 + P3 * c2, P2]])
    C = np.array([[-P3 * v[1] * s2, -P3 * (v[0] + v[1]) * s2], [P3 * v[0] * s2, 0.0]])
    G = np.array(
        [P4 * G0 * np.cos(q[0]) + P5 * G0 * np.cos(q[0] + q[1]), P5 * G0 * np.cos(q[0] + q[1])]
    )
    return M, C, G


def test_paper_arm_matches_closed_form(paper_robot, rng):
    r = paper_robot
    np.testing.assert_allclose(r.model.gravity.linear, [0, 0, -9.81])  # Pinocchio's default
    for _ in range(50):
        q, v, a = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2), rng.uniform(-5, 5, 2)
        M, C, G = closed_form(q, v)
        np.testing.assert_allclose(r.mass_matrix(q), M, atol=1e-9, rtol=0)
        np.testing.assert_allclose(r.gravity(q), G, atol=1e-9, rtol=0)
        np.testing.assert_allclose(r.nonlinear_effects(q, v), C @ v + G, atol=1e-9, rtol=0)
        np.testing.assert_allclose(r.coriolis_matrix(q, v), C, atol=1e-9, rtol=0)
        np.testing.assert_allclose(r.rnea(q, v, a), M @ a + C @ v + G, atol=1e-9, rtol=0)
        np.testing.assert_allclose(r.aba(q, v, M @ a + C @ v + G), a, atol=1e-9, rtol=0)


def test_robot_basics(paper_robot):
    r = paper_robot
    assert (r.nq, r.nv) == (2, 2)
    assert r.joint_names == ["joint1", "joint2"]
    np.testing.assert_allclose(r.upper, [np.pi, np.pi])
    np.testing.assert_allclose(r.effort_limit, [50, 50])
    q = np.array([0.3, -0.2])
    np.testing.assert_allclose(r.difference(q, r.integrate(q, np.array([0.1, 0.2]))), [0.1, 0.2])


def test_scaled_model_scales_dynamics(paper_robot, rng):
    heavy = paper_robot.scaled(1.2)
    q, v, a = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    np.testing.assert_allclose(heavy.rnea(q, v, a), 1.2 * paper_robot.rnea(q, v, a), rtol=1e-12)
    with pytest.raises(rbfnn.ParameterError, match="mass_scale"):
        paper_robot.scaled(-1)


def test_missing_and_malformed_urdf(tmp_path):
    with pytest.raises(URDFError, match="does not exist"):
        rbfnn.Robot.from_urdf(tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(URDFError, match=r"bad\.urdf.*not well-formed XML"):
        rbfnn.Robot.from_urdf(bad)
    with pytest.raises(URDFError, match="is a directory"):
        rbfnn.Robot.from_urdf(tmp_path)


def test_floating_base_is_refused(tmp_path):
    p = tmp_path / "floating.urdf"
    p.write_text("""<robot name="f">
      <link name="world"/><link name="body"><inertial><mass value="1"/>
      <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="free" type="floating"><parent link="world"/><child link="body"/></joint>
    </robot>""")
    with pytest.raises(URDFError, match=r"free.*fixed-base"):
        rbfnn.Robot.from_urdf(p)


def test_unknown_robot_name():
    with pytest.raises(URDFError, match="known robot name"):
        rbfnn.robots.load("no-such-arm")


CORPUS = Path(__file__).parent / "urdf_corpus"


@pytest.mark.parametrize(
    "file, message",
    [
        ("zero_effort.urdf", r"joint 'j1': <limit effort='0'> \(N m\); .* as no effort limit"),
        ("zero_velocity.urdf", r"<limit velocity='0'> \(m/s\); .* as no velocity limit"),
        ("no_range.urdf", r"lower='0.5' upper='0.5'> gives the revolute joint no range"),
    ],
)
def test_suspicious_joint_limits_warn(file, message):
    with pytest.warns(UserWarning, match=message) as got:
        robot = rbfnn.Robot.from_urdf(CORPUS / file)
    assert file in str(got[0].message)
    # What the warning says the framework does with them.
    assert np.all(np.isinf(robot.effort_limit)) == (file == "zero_effort.urdf")
    assert np.all(np.isinf(robot.velocity_limit)) == (file == "zero_velocity.urdf")
    if file == "no_range.urdf":  # a placeholder range counts as none: references can move it
        assert np.isinf(robot.angle_limits()).all()


def test_units_say_m_and_n_for_prismatic_joints(paper_robot):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        slider = rbfnn.Robot.from_urdf(CORPUS / "zero_velocity.urdf")
    assert slider.units() == [("m", "N")] and slider.prismatic.tolist() == [True]
    assert paper_robot.units() == [("rad", "N m")] * 2
    assert not paper_robot.prismatic.any()


def test_run_figures_label_each_joint_with_its_units(paper_robot, tmp_path, monkeypatch):
    import rbfnn.plots as plots
    import rbfnn.plots.runs as runs

    labels = []

    def keep(fig, path, dpi=120):
        labels.append([ax.get_ylabel() for ax in fig.axes])
        legend = fig.axes[0].get_legend()
        labels.append([t.get_text() for t in legend.get_texts()] if legend else [])
        return Path(path)

    monkeypatch.setattr(runs, "save_figure", keep)
    traj = rbfnn.trajectories.paper_trajectory()
    res = rbfnn.simulate(paper_robot, "pd", traj, 0.05, control_dt=0.01)
    plots.run_figures(res, tmp_path, "pd", units=[("rad", "N m"), ("m", "N")])
    assert labels[0] == ["|e1| (rad, m)", "tau (N m, N)"]
    assert labels[1] == ["joint 1 (rad, N m)", "joint 2 (m, N)"]
    plots.run_figures(res, tmp_path, "pd", units=paper_robot.units())
    assert labels[2] == ["|e1| (rad)", "tau (N m)"] and labels[3] == ["joint 1", "joint 2"]
