"""Fuzzing: random URDF mutations and random parameters give results or documented errors.

The suite runs a bounded number of examples; the benchmark mode runs more:

    RBFNN_FUZZ_EXAMPLES=2000 python -m pytest tests/test_fuzz.py

"Documented" means an :class:`rbfnn.errors.RbfnnError` (URDFError, TrajectoryError,
ParameterError, SimulationDiverged); warnings are allowed. Anything else is a bug.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

import rbfnn
from rbfnn.errors import RbfnnError
from rbfnn.robots import PAPER_URDF
from rbfnn.trajectories import Sinusoid

EXAMPLES = int(os.environ.get("RBFNN_FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

BASE = PAPER_URDF.read_text()
ATTR_VALUES = st.sampled_from(
    [
        "",
        "0",
        "-1",
        "nan",
        "inf",
        "1e308",
        "abc",
        "0 0",
        "1 2 3 4",
        "-0.5",
        "3.2",
        "world",
        "link1",
        "joint1",
        "revolute",
        "floating",
        "planar",
        "continuous",
        "prismatic",
        "fixed",
        "screw",
        "&",
        "<",
        "package://nowhere/x.stl",
    ]
)


@st.composite
def mutated_urdf(draw) -> bytes:
    """The paper arm's URDF after a few random structural or attribute mutations."""
    root = etree.fromstring(BASE.encode())
    for _ in range(draw(st.integers(1, 4))):
        elems = [e for e in root.iter() if isinstance(e.tag, str)]  # not comments
        el = elems[draw(st.integers(0, len(elems) - 1))]
        op = draw(st.sampled_from(["drop", "dup", "attr", "delattr", "text", "move"]))
        parent = el.getparent()
        if op == "drop" and parent is not None:
            parent.remove(el)
        elif op == "dup" and parent is not None:
            parent.append(etree.fromstring(etree.tostring(el)))
        elif op == "attr":
            name = draw(st.sampled_from(sorted(el.attrib) or ["name"]))
            el.set(name, draw(ATTR_VALUES))
        elif op == "delattr" and el.attrib:
            del el.attrib[draw(st.sampled_from(sorted(el.attrib)))]
        elif op == "text":
            el.text = draw(ATTR_VALUES)
        elif op == "move" and parent is not None and len(elems) > 2:
            target = elems[draw(st.integers(0, len(elems) - 1))]
            if el not in target.iterancestors() and target is not el:
                parent.remove(el)
                target.append(el)
    data = etree.tostring(root)
    if draw(st.booleans()) and draw(st.integers(0, 9)) == 0:  # sometimes truncate the file
        data = data[: draw(st.integers(0, len(data)))]
    return data


@FUZZ
@given(data=mutated_urdf())
def test_mutated_urdfs_load_or_fail_cleanly(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("fuzz") / "arm.urdf"
    p.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            robot = rbfnn.Robot.from_urdf(p)
        except RbfnnError:
            return
        # A model that loads must have usable dynamics.
        q = robot.neutral()
        a = robot.aba(q, np.zeros(robot.nv), np.zeros(robot.nv))
        assert a.shape == (robot.nv,)


CONTROLLERS = st.sampled_from(["pd", "pid", "mbff", "mbff-avg", "ctc", "rbfnn-o", "rbfnn-l"])
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -1.0, 1e-9, 1e9, 3.0, "auto", "abc", None]),
    st.lists(st.floats(-100, 100), min_size=0, max_size=4),
)


@FUZZ
@given(
    name=CONTROLLERS,
    params=st.dictionaries(
        st.sampled_from(
            ["K1", "K2", "KI", "sigma", "gamma", "w0", "m", "delta0", "kp", "kd", "lattice_levels"]
        ),
        NUMBERS,
        max_size=3,
    ),
    dt=st.one_of(st.sampled_from([0.01, 0.002, 0.05]), st.floats(-1, 1)),
    duration=st.one_of(st.sampled_from([0.05, 0.2]), st.floats(-1, 1)),
    substeps=st.one_of(st.integers(-1, 4), st.sampled_from([1.5, "2"])),
    integrator=st.sampled_from(["rk4", "euler", "rk45", ""]),
    amplitude=st.one_of(st.floats(-3, 3), st.sampled_from([np.nan, 50.0])),
    omega=st.one_of(st.floats(-5, 20), st.sampled_from([np.inf, 0.0])),
)
def test_random_parameters_give_results_or_documented_errors(
    paper_robot, name, params, dt, duration, substeps, integrator, amplitude, omega
):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            ctrl = rbfnn.make_controller(name, **params)
            traj = Sinusoid(amplitude=[amplitude, 0.5 * amplitude], omega=omega)
            res = rbfnn.simulate(
                paper_robot,
                ctrl,
                traj,
                duration,
                control_dt=dt,
                substeps=substeps,
                integrator=integrator,
                on_divergence="return",
            )
        except RbfnnError:
            return
    assert res.status in ("success", "diverged")
    assert np.all(np.isfinite(res.q))
