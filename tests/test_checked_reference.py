"""The checked default reference, against the URDF's own collision meshes."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import rbfnn
from rbfnn.errors import ParameterError
from rbfnn.robots.acm import PairDistances, candidate_pairs
from rbfnn.robots.collision_cache import clearance_model
from rbfnn.trajectories import FourierTrajectory
from rbfnn.trajectories.checked import checked_reference
from rbfnn.trajectories.clearance import check_clearance, lowest_point


def test_ur5s_checked_default_keeps_its_clearances_on_the_urdfs_meshes():
    """The generator's UR5 reference (seed 0) passes below the plane UR5's base stands on; the
    checked default does not. At samples twice as fine as its check's, the URDF's own meshes
    keep 2 cm above the floor, with the base and the first moving link left out, and 5 mm
    between the pairs the matrix checks. A mesh pair is computed where its links' simplified
    shapes (which contain the meshes) are within 3 cm; farther, the meshes are too."""
    robot = rbfnn.robots.load("ur5")
    assert not check_clearance(robot, FourierTrajectory.random(robot)).ok
    ck = checked_reference(robot)
    c = ck.clearance
    assert c.ok and c.clearance == (0.02, 0.005) and ck.seed == 0, c.failure()
    geom, acm = clearance_model(robot, clearance=0.005)
    simple = [(i, j) for i, j in candidate_pairs(geom)
              if not acm.allows(geom.links[i], geom.links[j])]  # fmt: skip
    near = PairDistances(robot, geom, simple)
    raw = robot.geometry("collision")
    names = [robot.model.frames[o.parentFrame].name for o in raw.geometryObjects]

    class Raw:
        model, links = raw, names

    pairs = [(i, j) for i, j in candidate_pairs(Raw) if not acm.allows(names[i], names[j])]
    parents = robot.model.parents
    objs = raw.geometryObjects
    watched = [k for k, o in enumerate(objs) if o.parentJoint != 0 and parents[o.parentJoint] != 0]
    traj = ck.trajectory
    t = np.linspace(0, traj.period, 2 * c.samples, endpoint=False)
    q, _, _ = traj.evaluate(t)
    data, gdata = robot.model.createData(), pin.GeometryData(raw)
    req = coal.DistanceRequest()
    low, least, computed = np.inf, np.inf, 0
    for x in robot.configuration(q):
        pin.forwardKinematics(robot.model, data, x)
        pin.updateGeometryPlacements(robot.model, data, raw, gdata)
        low = min(low, min(lowest_point(objs[k].geometry, gdata.oMg[k]) for k in watched))
        near.update(x)
        d = near.bounded(0.03)
        close = {frozenset((geom.links[i], geom.links[j]))
                 for (i, j), dk in zip(simple, d, strict=True) if dk < 0.03}  # fmt: skip
        for i, j in pairs:
            if frozenset((names[i], names[j])) in close:
                Ti, Tj = gdata.oMg[i], gdata.oMg[j]
                least = min(least, coal.distance(
                    objs[i].geometry, coal.Transform3s(Ti.rotation, Ti.translation),
                    objs[j].geometry, coal.Transform3s(Tj.rotation, Tj.translation), req,
                    coal.DistanceResult()))  # fmt: skip
                computed += 1
    assert low - c.floor_height >= 0.02
    assert computed > 0 and least >= 0.005


def test_where_nothing_is_in_the_way_the_checked_default_is_the_generators():
    """An arm with its floor and pairs clear at seed 0's best conditioned centre: the same
    reference as :meth:`FourierTrajectory.random`, found at the first try."""
    robot = rbfnn.robots.load("panda")
    ck = checked_reference(robot)
    raw = FourierTrajectory.random(robot)
    assert ck.seed == 0 and ck.tried == 1
    np.testing.assert_array_equal(ck.trajectory.offset, raw.offset)
    np.testing.assert_array_equal(ck.trajectory.sin_coeffs, raw.sin_coeffs)


def test_a_clearance_no_centre_keeps_is_a_one_line_error():
    robot = rbfnn.robots.load("ur5")
    with pytest.raises(ParameterError, match=r"ur5: none of the 257 candidate centres") as e:
        checked_reference(robot, clearance=(5.0, 0.005))
    assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="'seeds' parameter"):
        checked_reference(robot, seeds=0)


def _old_ur5_default(tmp_path):
    """UR5's reference of seed 0 from the raw generator, and one period of it as a CSV."""
    robot = rbfnn.robots.load("ur5")
    raw = FourierTrajectory.random(robot)
    t = np.arange(0, raw.period, 0.01)
    q, _, _ = raw.evaluate(t)
    path = tmp_path / "old_default.csv"
    header = ",".join(["t", *robot.velocity_joint_names])
    np.savetxt(path, np.c_[t, q], delimiter=",", header=header, comments="")
    return robot, raw, path


def test_the_old_ur5_default_is_refused_as_a_file_and_as_coefficients(tmp_path):
    from rbfnn.experiment import ExperimentConfig, build

    robot, raw, path = _old_ur5_default(tmp_path)
    cfg = ExperimentConfig(robot="ur5", controller="pd", duration=1.0, trajectory=str(path))
    line = r"ur5: the recorded reference .*old_default\.csv breaks its clearance: at t = "
    with pytest.raises(ParameterError, match=line + r".* below the floor") as e:
        build(cfg)
    assert "\n" not in str(e.value) and "--allow-collision" in str(e.value)
    # The same series given to the API by its coefficients.
    coeffs = FourierTrajectory(raw.offset, raw.sin_coeffs, raw.cos_coeffs, raw.period)
    fourier = ExperimentConfig(robot="ur5", controller="pd", duration=1.0)
    with pytest.raises(ParameterError, match=r"the given reference breaks .* the floor"):
        build(fourier, robot=robot, trajectory=coeffs)
    # An explicit seed 0 is the same reference.
    with pytest.raises(ParameterError, match=r"the Fourier reference of seed 0 breaks"):
        build(fourier.replace(seed=0), robot=robot)
    with pytest.warns(UserWarning, match=r"below the floor.*it runs \(allow_collision\)"):
        exp = build(cfg.replace(allow_collision=True))
    assert exp.trajectory.period == pytest.approx(raw.period, rel=1e-3)


def test_the_default_run_records_the_seed_of_its_checked_reference(tmp_path):
    from rbfnn.experiment import ExperimentConfig, build

    exp = build(ExperimentConfig(robot="ur5", controller="pd", duration=1.0))
    ck = checked_reference(exp.robot)
    assert exp.seed == ck.seed
    np.testing.assert_array_equal(exp.trajectory.offset, ck.trajectory.offset)
    np.testing.assert_array_equal(exp.trajectory.sin_coeffs, ck.trajectory.sin_coeffs)


def test_the_search_is_kept_on_disk_for_the_same_inputs_only(monkeypatch):
    """A second search of the same arm and settings reads the first one's result, with no
    check made; a heavier model or another clearance searches again."""
    from rbfnn.trajectories import checked

    robot = rbfnn.robots.load("panda")
    first = checked_reference(robot, cache=False)
    again = checked_reference(robot)  # searched and kept
    np.testing.assert_array_equal(again.trajectory.sin_coeffs, first.trajectory.sin_coeffs)

    def no_check(*args, **kwargs):
        raise AssertionError("a kept search made a check")

    monkeypatch.setattr(checked, "check_clearance", no_check)
    kept = checked_reference(robot)
    assert kept.seed == first.seed and kept.clearance.ok
    np.testing.assert_array_equal(kept.trajectory.offset, first.trajectory.offset)
    assert kept.clearance.self_distance == first.clearance.self_distance
    with pytest.raises(AssertionError, match="a kept search"):
        checked_reference(rbfnn.robots.with_payload(robot, 1.0))
    with pytest.raises(AssertionError, match="a kept search"):
        checked_reference(robot, clearance=(0.03, 0.005))
