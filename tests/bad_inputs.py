"""The corpus of bad inputs and their documented outcomes.

Each case is run by ``tests/test_bad_inputs.py``, and ``docs/bad_inputs.md`` is generated from
these cases (``python tests/bad_inputs.py > docs/bad_inputs.md``), so the table cannot drift
from what the framework does: a test regenerates it and compares.
"""

from __future__ import annotations

import re
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import rbfnn
import rbfnn.experiment
import rbfnn.identification
import rbfnn.io
import rbfnn.paper
import rbfnn.published
import rbfnn.robots.acm
import rbfnn.sweep
from rbfnn.errors import RbfnnError

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path("tests") / "urdf_corpus"  # relative, so that messages name it so
MJCF = Path("tests") / "mjcf_corpus"
REFERENCES = Path("tests") / "reference_corpus"


@dataclass(frozen=True)
class Case:
    """A bad input, what it is, and what must come out (``error`` class name or ``warning``)."""

    name: str
    what: str
    outcome: str
    match: str
    run: Callable[[], object]
    #: (pattern, replacement) for the part of the message that depends on the machine (its
    #: free memory), so that the generated page is the same on every machine.
    mask: tuple[str, str] | None = None


def _reference(**settings):
    """The reference of ``rbfnn run --robot ur5`` with these settings."""
    config = rbfnn.experiment.ExperimentConfig(robot="ur5", **settings)
    return rbfnn.experiment.build_trajectory(config, rbfnn.experiment.build_robot(config))


def _urdf(file: str, **kwargs) -> Callable[[], object]:
    return lambda: rbfnn.Robot.from_urdf(CORPUS / file, **kwargs)


def _mjcf(file: str):
    return rbfnn.Plant(rbfnn.robots.load("paper_2dof"), engine="mujoco", mjcf=MJCF / file)


def _paper():
    return rbfnn.robots.load("paper_2dof"), rbfnn.trajectories.paper_trajectory()


def _simulate(ctrl, duration=1.0, **kw):
    robot, traj = _paper()
    return rbfnn.simulate(robot, ctrl, traj, duration, control_dt=0.01, **kw)


def _no_effort():
    robot = rbfnn.robots.load("paper_2dof").copy()
    robot.model.effortLimit = np.zeros(2)  # as a URDF that leaves effort out
    return robot


def _view_files(paths):
    from rbfnn.commands.view import result_files

    return result_files(paths)


def _build_seed0_ur5():
    from rbfnn.experiment import ExperimentConfig, build

    return build(ExperimentConfig(robot="ur5", controller="pd", duration=1.0, seed=0))


def _ramp(t):
    t = np.asarray(t, dtype=float)[:, None]
    return t * np.ones((1, 2)), np.ones((len(t), 2)), np.zeros((len(t), 2))


def _nan_ref(t):
    t = np.asarray(t, dtype=float)[:, None]
    q = np.sin(t) * np.ones((1, 2))
    q[t[:, 0] > 1.0] = np.nan
    return q, q, q


URDF_CASES = [
    Case("empty.urdf", "an empty file", "URDFError", "is empty", _urdf("empty.urdf")),
    Case(
        "not_xml.urdf",
        "text that is not XML",
        "URDFError",
        "not well-formed XML",
        _urdf("not_xml.urdf"),
    ),
    Case(
        "truncated.urdf",
        "XML cut off mid-attribute",
        "URDFError",
        "not well-formed XML",
        _urdf("truncated.urdf"),
    ),
    Case(
        "no_links.urdf",
        "a robot without links",
        "URDFError",
        "no <link> element",
        _urdf("no_links.urdf"),
    ),
    Case(
        "unknown_link.urdf",
        "a joint naming an undefined link",
        "URDFError",
        "names child link 'ghost', which is not defined",
        _urdf("unknown_link.urdf"),
    ),
    Case(
        "kinematic_loop.urdf",
        "joints forming a closed loop",
        "URDFError",
        "closed loop",
        _urdf("kinematic_loop.urdf"),
    ),
    Case(
        "duplicate_names.urdf",
        "two links with one name",
        "URDFError",
        "more than once",
        _urdf("duplicate_names.urdf"),
    ),
    Case(
        "two_trees.urdf",
        "links that form two trees",
        "URDFError",
        "2 root links",
        _urdf("two_trees.urdf"),
    ),
    Case(
        "revolute_without_limits.urdf",
        "a revolute joint without <limit>",
        "URDFError",
        "has no <limit",
        _urdf("revolute_without_limits.urdf"),
    ),
    Case(
        "unknown_joint_type.urdf",
        "a joint of type 'screw'",
        "URDFError",
        "has type 'screw'",
        _urdf("unknown_joint_type.urdf"),
    ),
    Case(
        "floating_root.urdf",
        "a floating base",
        "URDFError",
        "fixed-base",
        _urdf("floating_root.urdf"),
    ),
    Case(
        "planar_root.urdf",
        "a planar root joint",
        "URDFError",
        "planar joint",
        _urdf("planar_root.urdf"),
    ),
    Case(
        "negative_mass.urdf",
        "a link of mass -2 kg",
        "URDFError",
        "mass -2 kg",
        _urdf("negative_mass.urdf"),
    ),
    Case(
        "zero_mass_moving_link.urdf",
        "a moving link with zero mass and inertia",
        "URDFError",
        "moves no mass or inertia",
        _urdf("zero_mass_moving_link.urdf"),
    ),
    Case(
        "inertia_not_positive.urdf",
        "an inertia tensor with a negative moment",
        "URDFError",
        "positive semi-definite",
        _urdf("inertia_not_positive.urdf"),
    ),
    Case(
        "mass_not_a_number.urdf",
        "mass value='abc'",
        "URDFError",
        "expected a number",
        _urdf("mass_not_a_number.urdf"),
    ),
    Case(
        "mimic_nowhere.urdf",
        "a mimic joint pointing nowhere",
        "URDFError",
        "mimics joint 'nowhere'",
        _urdf("mimic_nowhere.urdf"),
    ),
    Case(
        "no_moving_joint.urdf",
        "only fixed joints",
        "URDFError",
        "no movable joint",
        _urdf("no_moving_joint.urdf"),
    ),
    Case(
        "missing_mesh.urdf",
        "a mesh file that does not exist",
        "warning",
        "mesh file\\(s\\) not found",
        _urdf("missing_mesh.urdf"),
    ),
    Case(
        "directory.urdf",
        "a directory instead of a file",
        "URDFError",
        "is a directory",
        _urdf("directory.urdf"),
    ),
    Case(
        "external_entity.urdf",
        "an external entity (file:///etc/passwd)",
        "URDFError",
        "entities are never expanded",
        _urdf("external_entity.urdf"),
    ),
    Case(
        "missing.urdf",
        "a path that does not exist",
        "URDFError",
        "does not exist",
        _urdf("missing.urdf"),
    ),
    Case(
        "limits_swapped.urdf",
        "a revolute joint with lower='2' above upper='-2'",
        "URDFError",
        "has lower='2' above upper='-2' \\(rad\\); expected lower <= upper",
        _urdf("limits_swapped.urdf"),
    ),
    Case(
        "zero_axis.urdf",
        "a revolute joint with `<axis xyz='0 0 0'>`",
        "URDFError",
        "a zero axis",
        _urdf("zero_axis.urdf"),
    ),
    Case(
        "axis_not_finite.urdf",
        "a joint axis with a NaN component",
        "URDFError",
        "expected three finite numbers",
        _urdf("axis_not_finite.urdf"),
    ),
    Case(
        "zero_effort.urdf",
        "a joint with effort='0'",
        "warning",
        "treats a zero effort limit as no effort limit",
        _urdf("zero_effort.urdf"),
    ),
    Case(
        "zero_velocity.urdf",
        "a prismatic joint with velocity='0'",
        "warning",
        "treats a zero velocity limit as no velocity limit",
        _urdf("zero_velocity.urdf"),
    ),
    Case(
        "no_range.urdf",
        "a revolute joint with lower == upper",
        "warning",
        "no range of motion",
        _urdf("no_range.urdf"),
    ),
    Case(
        "inertia_rounded.urdf",
        "a finger's inertia with a moment of -3.6e-6 against 7.5e-5 kg m^2, as CAD rounding "
        "leaves it",
        "warning",
        r"link 'finger': .* 5\.0% of the largest moment .* rbfnn uses that tensor .* a relative "
        r"Frobenius change of 0\.036",
        _urdf("inertia_rounded.urdf"),
    ),
    Case(
        "inertia_rounded.urdf, inertia='strict'",
        "the same file, loaded with inertia='strict'",
        "URDFError",
        "inertia='strict' refuses it",
        _urdf("inertia_rounded.urdf", inertia="strict"),
    ),
    Case(
        "inertia_triangle_far.urdf",
        "principal moments 0.001, 0.002, 0.01 kg m^2 (the triangle inequality broken by 40 %)",
        "warning",
        "more than rounding explains, so the link is not a physical rigid body; rbfnn "
        "simulates the tensor as written",
        _urdf("inertia_triangle_far.urdf"),
    ),
    Case(
        "inertia_triangle_far.urdf, inertia='strict'",
        "the same file, loaded with inertia='strict'",
        "URDFError",
        "more than the 8.7% that rounding in a CAD export explains",
        _urdf("inertia_triangle_far.urdf", inertia="strict"),
    ),
    Case(
        "inertia='exact'",
        "Robot.from_urdf(..., inertia='exact')",
        "ParameterError",
        "The 'inertia' parameter of Robot.from_urdf must be 'repair' or 'strict'",
        _urdf("inertia_rounded.urdf", inertia="exact"),
    ),
    Case(
        "mimic_leader_moves.urdf",
        "a gripper's second finger mimics the first, which moves",
        "warning",
        r"cannot simulate a mimic joint.* lock_joints=\['finger_left'\]",
        _urdf("mimic_leader_moves.urdf"),
    ),
    Case(
        "mimic_cycle.urdf",
        "two joints that mimic each other",
        "URDFError",
        r"follow each other in a cycle \(j1 -> j2 -> j1\)",
        _urdf("mimic_cycle.urdf"),
    ),
    Case(
        "mimic_multiplier_nan.urdf",
        "a mimic multiplier of 'nan'",
        "URDFError",
        "has multiplier='nan'; expected a finite number",
        _urdf("mimic_multiplier_nan.urdf"),
    ),
]

OTHER_CASES = [
    Case(
        "K2 < 0",
        "RBFNN(K2=[-1, 3])",
        "ParameterError",
        r"The 'K2' parameter of RBFNN must be positive",
        lambda: rbfnn.RBFNN(K2=[-1, 3]),
    ),
    Case(
        "sigma = 0",
        "RBFNN(sigma=0)",
        "ParameterError",
        "'sigma' parameter of RBFNN",
        lambda: rbfnn.RBFNN(sigma=0),
    ),
    Case(
        "unknown controller",
        "make_controller('lqr')",
        "ParameterError",
        "Unknown controller 'lqr'",
        lambda: rbfnn.make_controller("lqr"),
    ),
    Case(
        "more nodes than samples",
        "RBFNN(m=20, kmeans_samples=10) on the paper arm",
        "ParameterError",
        "exceeds the 10 samples",
        lambda: _simulate(rbfnn.RBFNN(m=20, kmeans_samples=10)),
    ),
    Case(
        "gains of the wrong length",
        "PID(K1=[1, 2, 3]) on a 2-DOF arm",
        "ParameterError",
        "one entry per joint",
        lambda: _simulate(rbfnn.PID(K1=[1, 2, 3])),
    ),
    Case(
        "non-periodic reference",
        "a ramp claimed periodic with T = 3 s",
        "TrajectoryError",
        "not periodic with period 3",
        lambda: rbfnn.trajectories.FunctionTrajectory(_ramp, period=3.0),
    ),
    Case(
        "reference with NaN",
        "q_d becomes NaN after 1 s",
        "TrajectoryError",
        "NaN or Inf",
        lambda: rbfnn.trajectories.FunctionTrajectory(_nan_ref, 2 * np.pi),
    ),
    Case(
        "reference through the table",
        "UR5 with --seed 0 (the generator's raw series: 0.59 m below its base plane)",
        "ParameterError",
        "below the floor",
        lambda: _build_seed0_ur5(),
    ),
    Case(
        "control_dt = 0",
        "simulate(..., control_dt=0)",
        "ParameterError",
        "'control_dt' parameter of simulate must be positive",
        lambda: rbfnn.simulate(*_paper()[:1], "pid", _paper()[1], 1.0, control_dt=0),
    ),
    Case(
        "diverging run",
        "PID with K2 = 500 at 0.01 s (unstable sampled loop)",
        "SimulationDiverged",
        "diverged at t = .* joint",
        lambda: _simulate(rbfnn.PID(K1=[10, 10], K2=[500, 500], KI=0), duration=20.0),
    ),
    Case(
        "malformed centres CSV",
        "rbfnn paper --centers with 3 columns",
        "ParameterError",
        "6 columns",
        lambda: rbfnn.published.load_centers(CORPUS / "centers_3cols.csv"),
    ),
    Case(
        "sweep without a grid",
        "a sweep file with no [grid]",
        "ParameterError",
        "non-empty \\[grid\\]",
        lambda: rbfnn.sweep.spec_from_dict({}),
    ),
    Case(
        "NaN sinusoid amplitude",
        "Sinusoid(amplitude=[nan, 1])",
        "TrajectoryError",
        "'amplitude' parameter of Sinusoid must be finite",
        lambda: rbfnn.trajectories.Sinusoid(amplitude=[np.nan, 1.0]),
    ),
    Case(
        "model given by name",
        "MBFF(model='x') (rbfnn run --param model=x)",
        "ParameterError",
        "The 'model' parameter of MBFF must be a Robot",
        lambda: rbfnn.MBFF(model="x"),
    ),
    Case(
        "unknown controller parameter",
        "make_controller('rbfnn-o', foo=1) (--param foo=1)",
        "ParameterError",
        r"has no parameter\(s\) 'foo'; its parameters are",
        lambda: rbfnn.make_controller("rbfnn-o", foo=1),
    ),
    Case(
        "sweep on an unknown robot",
        "a sweep file with robot = 'ur6'",
        "ParameterError",
        "robot 'ur6'",
        lambda: rbfnn.sweep.spec_from_dict({"experiment": {"robot": "ur6"}, "grid": {"m": [5]}}),
    ),
    Case(
        "unknown sweep grid key",
        "a sweep file whose [grid] names 'mm'",
        "ParameterError",
        "key 'mm' is neither an experiment setting nor a parameter",
        lambda: rbfnn.sweep.spec_from_dict(
            {"experiment": {"robot": "paper_2dof"}, "grid": {"mm": [5]}}
        ),
    ),
    Case(
        "replay shorter than its window",
        "rbfnn paper --published --duration 50",
        "ParameterError",
        "'duration' parameter of replay must be at least 100 s",
        lambda: rbfnn.published.replay(np.zeros((20, 6)), duration=50.0),
    ),
    Case(
        "paper run shorter than the table window",
        "rbfnn paper --duration 5",
        "warning",
        "shorter than Table I's 10 s window",
        lambda: rbfnn.paper.table_window(5.0),
    ),
    Case(
        "centres CSV with NaN",
        "rbfnn paper --centers with a 'nan'",
        "ParameterError",
        r"column 2 \(q_d2\) is nan",
        lambda: rbfnn.published.load_centers(CORPUS / "centers_nan.csv"),
    ),
    Case(
        "centres path is a directory",
        "rbfnn paper --centers DIR",
        "ParameterError",
        "is a directory; expected a CSV file",
        lambda: rbfnn.published.load_centers(CORPUS),
    ),
    Case(
        "duration of 1e15 s",
        "a run whose records would not fit in memory",
        "ParameterError",
        r"would record 11\.1 EiB in memory \(100,000,000,000,000,000 ticks, nv = 2\) but .* are "
        r"available; a 'duration' of at most .* s fits",
        lambda: _simulate("pd", duration=1e15),
        (
            r"but [\d.]+ \w+ are available; a 'duration' of at most \S+ s",
            "but MEMORY are available; a 'duration' of at most D s",
        ),
    ),
    Case(
        "chain100000",
        "a generated chain of 100,000 joints",
        "ParameterError",
        "must be at most 256 joints",
        lambda: rbfnn.robots.load("chain100000"),
    ),
    Case(
        "rbfnn view docs/",
        "a folder to view that holds no results",
        "ParameterError",
        r"docs: a folder with no result.npz and no runs/\*.npz",
        lambda: _view_files(["docs"]),
    ),
    Case(
        "junk result file",
        "Result.load of a file that is not a .npz",
        "ParameterError",
        r"not a readable rbfnn result file \(not a .npz archive\)",
        lambda: rbfnn.Result.load(CORPUS / "not_xml.urdf"),
    ),
    Case(
        "--out on a file",
        "an output folder that is an existing file",
        "ParameterError",
        "it is an existing file",
        lambda: rbfnn.io.prepare_output_dir("README.md", "--out"),
    ),
    Case(
        "--out under a file",
        "an output folder inside a file",
        "ParameterError",
        "'README.md' is a file",
        lambda: rbfnn.io.prepare_output_dir(Path("README.md") / "sub", "--out"),
    ),
    Case(
        "--json on a folder",
        "an output file that is an existing folder",
        "ParameterError",
        "it is an existing folder",
        lambda: rbfnn.io.prepare_output_file("docs", "--json"),
    ),
    Case(
        "--encoder-resolution-m -1e-6",
        "a negative encoder resolution",
        "ParameterError",
        "'encoder_resolution_m' parameter of Sensing must be",
        lambda: rbfnn.Sensing(encoder_resolution_m=-1e-6),
    ),
    Case(
        "--sensor-delay 500 --duration 1",
        "a measurement delay longer than the run (100 ticks at 100 Hz)",
        "ParameterError",
        "'delay' parameter of Sensing must be shorter than the run of simulate, 100 ticks",
        lambda: _simulate("pd", sensing=rbfnn.Sensing(delay=500)),
    ),
    Case(
        "--command-delay 500 --duration 1",
        "a command delay longer than the run",
        "ParameterError",
        "'delay' parameter of Actuation must be shorter than the run of simulate, 100 ticks",
        lambda: _simulate("pd", actuation=rbfnn.Actuation(delay=500)),
    ),
    Case(
        "--velocity diff:80 at 100 Hz",
        "a velocity filter's cutoff above the Nyquist rate of the loop",
        "ParameterError",
        "must be below the Nyquist rate of the control loop, 50 Hz",
        lambda: _simulate("pd", sensing=rbfnn.Sensing(velocity="diff:80")),
    ),
    Case(
        "--velocity kalman",
        "an unknown velocity source",
        "ParameterError",
        "'velocity' parameter of Sensing must be one of 'true', 'sensor', 'diff'",
        lambda: rbfnn.Sensing(velocity="kalman"),
    ),
    Case(
        "--velocity-noise 0.01 alone",
        "a velocity sensor's noise without a velocity sensor",
        "ParameterError",
        "needs velocity='sensor'",
        lambda: rbfnn.Sensing(velocity_noise=0.01),
    ),
    Case(
        "align_reference: 'yes' in a config",
        "a reference alignment that is not True or False",
        "ParameterError",
        "'align_reference' parameter of Sensing must be True or False",
        lambda: rbfnn.experiment.ExperimentConfig(align_reference="yes"),
    ),
    Case(
        "--slew 0",
        "a slew limit of zero",
        "ParameterError",
        "'slew' parameter of Actuation must be positive",
        lambda: rbfnn.Actuation(slew=0.0),
    ),
    Case(
        "--no-load-speed on a joint with no effort limit",
        "a torque-speed envelope on a URDF joint without an effort limit",
        "ParameterError",
        "needs a finite effort limit on every joint",
        lambda: rbfnn.Actuation(no_load_speed=3.0).check(_no_effort(), 0.01, 100, None),
    ),
    Case(
        "--profile lab",
        "an unknown hardware profile",
        "ParameterError",
        "'profile' setting must be one of ideal, industrial, hobby",
        lambda: rbfnn.experiment.ExperimentConfig(profile="lab"),
    ),
    Case(
        "--trajectory circle --center 3,0,0.5",
        "a tool path out of the arm's reach (UR5 reaches about 0.85 m)",
        "TrajectoryError",
        r"out of reach of the arm at t = 0 s .* the closest the frame gets is .* mm away",
        lambda: _reference(trajectory="circle", center=[3.0, 0.0, 0.5]),
    ),
    Case(
        "--trajectory circle --frame nowhere",
        "a tool path of a frame the URDF does not have",
        "ParameterError",
        "has no frame 'nowhere' for the tool path; its frames:",
        lambda: _reference(trajectory="circle", frame="nowhere"),
    ),
    Case(
        "--trajectory ur5_wrong_columns.csv",
        "a recorded trajectory whose columns are not the arm's joints",
        "ParameterError",
        "the header must be 't' then the arm's joints .*missing wrist_3_joint; not joints of "
        "the arm: gripper",
        lambda: _reference(trajectory=str(REFERENCES / "ur5_wrong_columns.csv")),
    ),
    Case(
        "--trajectory ur5_uneven_times.csv",
        "a recorded trajectory sampled at uneven times",
        "ParameterError",
        "the times must increase in even steps",
        lambda: _reference(trajectory=str(REFERENCES / "ur5_uneven_times.csv")),
    ),
    Case(
        "--trajectory path --points waypoints_two_columns.csv",
        "waypoints whose header is neither the joints nor x,y,z",
        "ParameterError",
        "the header must be an optional 't', then either x,y,z",
        lambda: _reference(trajectory="path", points=str(REFERENCES / "waypoints_two_columns.csv")),
    ),
    Case(
        "--mjcf paper_2dof_unknown_joint.xml",
        "a user's MJCF with a joint the URDF does not have (joint2 renamed elbow)",
        "ParameterError",
        "joint 'elbow' of the MJCF file .* has no match among the joints of paper_2dof",
        lambda: _mjcf("paper_2dof_unknown_joint.xml"),
    ),
    Case(
        "--mjcf paper_2dof_one_joint.xml",
        "a user's MJCF without one of the URDF's joints",
        "ParameterError",
        "joint 'joint2' of paper_2dof has no match in the MJCF file",
        lambda: _mjcf("paper_2dof_one_joint.xml"),
    ),
    Case(
        "--mjcf paper_2dof_axis.xml",
        "a user's MJCF whose joint turns the other way",
        "ParameterError",
        r"has the axis \[0, 1, 0\] .* has \[0, -1, 0\]; expected the same axis",
        lambda: _mjcf("paper_2dof_axis.xml"),
    ),
    Case(
        "--mjcf paper_2dof_range.xml",
        "a user's MJCF whose joint range is not the URDF's",
        "ParameterError",
        r"has the range \[-1.5, 1.5\] but joint1 of paper_2dof has",
        lambda: _mjcf("paper_2dof_range.xml"),
    ),
    Case(
        "--mjcf paper_2dof_slide.xml",
        "a user's MJCF with a slide for a revolute joint",
        "ParameterError",
        "is a slide but joint2 of paper_2dof is revolute",
        lambda: _mjcf("paper_2dof_slide.xml"),
    ),
    Case(
        "--mjcf paper_2dof_free.xml",
        "a user's MJCF with a floating base",
        "ParameterError",
        "joint 'base' of the MJCF file .* is a free joint",
        lambda: _mjcf("paper_2dof_free.xml"),
    ),
    Case(
        "--mjcf missing.xml",
        "an MJCF file that does not exist",
        "ParameterError",
        "'mjcf' parameter of Plant must name an MJCF file",
        lambda: _mjcf("missing.xml"),
    ),
    Case(
        "--mjcf not_xml.urdf",
        "a file MuJoCo cannot read as a model",
        "ParameterError",
        r"The MJCF file tests/urdf_corpus/not_xml.urdf could not be loaded: XML parse error",
        lambda: rbfnn.Plant(_paper()[0], engine="mujoco", mjcf=CORPUS / "not_xml.urdf"),
    ),
    Case(
        "--plant pinocchio --mjcf FILE",
        "a user's MJCF for the Pinocchio plant",
        "ParameterError",
        "'mjcf' setting of ExperimentConfig sets the MuJoCo plant; it needs plant='mujoco'",
        lambda: rbfnn.experiment.ExperimentConfig(mjcf=str(MJCF / "paper_2dof.xml")),
    ),
    Case(
        "--plant mujoco --integrator euler",
        "the Pinocchio plant's integrator for the MuJoCo plant",
        "ParameterError",
        "the MuJoCo plant integrates with its 'mujoco_integrator'",
        lambda: rbfnn.experiment.ExperimentConfig(plant="mujoco", integrator="euler"),
    ),
    Case(
        "--plant mujoco --mujoco-timestep 0.0003",
        "a MuJoCo step that does not divide the control period",
        "ParameterError",
        "'mujoco_timestep' setting of ExperimentConfig must divide the control period",
        lambda: rbfnn.experiment.ExperimentConfig(plant="mujoco", mujoco_timestep=3e-4),
    ),
    Case(
        "--mjcf FILE --payload 1",
        "a payload on a user's MJCF",
        "ParameterError",
        "add the payload to the file",
        lambda: rbfnn.experiment.ExperimentConfig(
            plant="mujoco", mjcf=str(MJCF / "paper_2dof.xml"), payload=1.0
        ),
    ),
    Case(
        "identify --log paper_2dof_log_wrong_columns.csv",
        "a log whose columns are not the arm's joints and torques",
        "ParameterError",
        r"the header must be t, the joints of paper_2dof .*missing joint2; not the arm's: elbow",
        lambda: rbfnn.identification.from_csv(
            REFERENCES / "paper_2dof_log_wrong_columns.csv", _paper()[0]
        ),
    ),
    Case(
        "--model model_negative_armature.json",
        "an identification file with a negative armature",
        "ParameterError",
        r"joint 'joint1' has armature = -0.02; expected a number >= 0",
        lambda: rbfnn.experiment.ExperimentConfig(
            robot="paper_2dof", model=str(REFERENCES / "model_negative_armature.json")
        ),
    ),
    Case(
        "--model FILE --identify",
        "an identification file and an identification run at once",
        "ParameterError",
        "'model' and 'identify' settings of ExperimentConfig both give the controllers",
        lambda: rbfnn.experiment.ExperimentConfig(
            robot="paper_2dof",
            model=str(REFERENCES / "model_negative_armature.json"),
            identify=True,
        ),
    ),
    Case(
        "--clearance -0.01",
        "a negative clearance",
        "ParameterError",
        "'clearance' parameter of ExperimentConfig must be two distances >= 0",
        lambda: rbfnn.experiment.ExperimentConfig(clearance=[-0.01, 0.005]),
    ),
    Case(
        "floor='table'",
        "a floor that is not a height",
        "ParameterError",
        "'floor' parameter of ExperimentConfig must be a height in m",
        lambda: rbfnn.experiment.ExperimentConfig(floor="table"),
    ),
    Case(
        "--srdf missing.srdf",
        "an SRDF that does not exist",
        "ParameterError",
        "'srdf' parameter of ExperimentConfig must be an SRDF file",
        lambda: rbfnn.experiment.ExperimentConfig(srdf="missing.srdf"),
    ),
    Case(
        "srdf naming another arm's link",
        "an SRDF whose disabled pair names a link the arm lacks",
        "ParameterError",
        r"names the link 'panda_link1', which paper_2dof does not have",
        lambda: rbfnn.robots.acm.read_srdf(REFERENCES / "panda_pair.srdf", _paper()[0]),
    ),
]

CASES = URDF_CASES + OTHER_CASES


def run_case(case: Case) -> tuple[str, str]:
    """Run a case: ``("ok" | "warning" | <error class>, message)``; other exceptions propagate."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            case.run()
        except RbfnnError as exc:
            return type(exc).__name__, str(exc)
    if caught:
        return "warning", str(caught[0].message)
    return "ok", ""


def table() -> str:
    """The Markdown page of every bad input tried and its outcome."""
    lines = [
        "# Bad inputs and what rbfnn does with them",
        "",
        "Generated from the test corpus (`tests/bad_inputs.py`, `tests/urdf_corpus/`) by",
        "`python tests/bad_inputs.py > docs/bad_inputs.md`; `tests/test_bad_inputs.py` checks that",
        "this page is current. Every error is an `rbfnn.errors.RbfnnError`; the command line",
        "prints it as one line on stderr and exits with code 2 (`--debug` shows the traceback).",
        "",
        "| input | what it is | outcome | message |",
        "|---|---|---|---|",
    ]
    for case in CASES:
        kind, msg = run_case(case)
        if case.mask is not None:
            msg = re.sub(*case.mask, msg)
        msg = msg.replace("|", "\\|").replace("\n", " ")
        lines.append(f"| `{case.name}` | {case.what} | {kind} | {msg} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    import os

    os.chdir(REPO)
    sys.stdout.write(table())
