"""Collision geometry, the allowed-collision matrix and the clearance check, against references
computed another way: closed-form distances, the SRDF that ships with UR5, forward kinematics
of the joint origins and the URDF's own meshes."""

from __future__ import annotations

import warnings
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import rbfnn
from rbfnn.robots.acm import candidate_pairs, generate_acm, link_distances, read_srdf
from rbfnn.robots.collision import collision_geometry, outer_polytope, support_directions
from rbfnn.trajectories.clearance import DELTA, check_clearance, lowest_point


def _segment_distance(p0, p1, q0, q1, n=2001):
    """Least distance between two segments, by brute force over one parameter and the exact
    projection on the other (independent of coal's GJK)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    P = p0 + s * (p1 - p0)
    d = q1 - q0
    u = np.clip(((P - q0) @ d) / (d @ d), 0.0, 1.0)
    Q = q0 + u[:, None] * d
    return float(np.linalg.norm(P - Q, axis=1).min())


def test_capsule_distances_against_the_closed_form():
    rng = np.random.default_rng(4)
    for _ in range(5):
        r1, r2, h1, h2 = rng.uniform(0.02, 0.1, 4)
        R1 = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
        R2 = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
        t1, t2 = rng.normal(0, 0.2, 3), rng.normal(0, 0.2, 3) + np.array([0.6, 0, 0])
        M1, M2 = pin.SE3(R1, t1), pin.SE3(R2, t2)
        T1 = coal.Transform3s(R1, t1)
        T2 = coal.Transform3s(R2, t2)
        c1, c2 = coal.Capsule(r1, 2 * h1), coal.Capsule(r2, 2 * h2)
        got = coal.distance(c1, T1, c2, T2, coal.DistanceRequest(), coal.DistanceResult())
        a = [M1.act(np.array([0, 0, s * h1])) for s in (-1, 1)]
        b = [M2.act(np.array([0, 0, s * h2])) for s in (-1, 1)]
        want = _segment_distance(*a, *b) - r1 - r2
        assert got == pytest.approx(want, abs=1e-6)
        # A capsule above a plane: its lower end's height less the radius.
        low = min(p[2] for p in a) - r1
        assert lowest_point(c1, M1) == pytest.approx(low, abs=1e-12)


def test_lowest_points_of_primitives_against_their_surfaces():
    rng = np.random.default_rng(5)
    R = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
    M = pin.SE3(R, np.array([0.1, -0.2, 0.3]))
    u = rng.normal(size=(20000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    box = coal.Box(0.2, 0.1, 0.4)
    corners = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.05, 0.05) for z in (-0.2, 0.2)])
    assert lowest_point(box, M) == pytest.approx(min(M.act(c)[2] for c in corners), abs=1e-12)
    cyl = coal.Cylinder(0.05, 0.3)
    ang = np.linspace(0, 2 * np.pi, 20001)
    rim = [np.array([0.05 * np.cos(a), 0.05 * np.sin(a), z]) for a in ang for z in (-0.15, 0.15)]
    want = min((R @ p)[2] for p in rim) + 0.3
    assert lowest_point(cyl, M) == pytest.approx(want, abs=1e-8)
    sph = coal.Sphere(0.07)
    assert lowest_point(sph, M) == pytest.approx(0.3 - 0.07)


def test_the_outer_polytope_contains_its_points():
    rng = np.random.default_rng(6)
    P = rng.normal(size=(500, 3)) * np.array([0.1, 0.03, 0.2])
    V = outer_polytope(P)
    D = support_directions()
    # Every point is inside every supporting half-space, and the polytope's extent along any
    # direction of the set is the points' own.
    np.testing.assert_allclose((V @ D.T).max(axis=0), (P @ D.T).max(axis=0), atol=1e-5)
    from scipy.spatial import Delaunay

    assert Delaunay(V).find_simplex(P).min() >= 0


def test_ur5_matrix_against_its_srdf():
    """The SRDF that ships with UR5 (example-robot-data) against the generated matrix: their
    adjacent pairs agree; a pair the SRDF leaves out and the matrix checks is one the URDF's
    own meshes show in contact at some configuration within the limits; a pair the matrix
    leaves out and the SRDF checks never comes within the clearance on those meshes."""
    robot = rbfnn.robots.load("ur5")
    srdf = Path(robot.urdf_path).parents[1] / "srdf" / "ur5.srdf"
    if not srdf.exists():
        pytest.skip("example-robot-data ships no ur5.srdf here")
    geom = collision_geometry(robot)
    acm = generate_acm(robot, geom, samples=2000)
    theirs = read_srdf(srdf, robot)
    assert acm.count("adjacent") >= 5
    links = set(geom.links)
    mine = set(acm.reasons)
    srdf_pairs = {k for k in theirs.reasons if k[0] in links and k[1] in links}
    raw = robot.geometry("collision")
    names = [robot.model.frames[o.parentFrame].name for o in raw.geometryObjects]

    class Raw:
        model, links = raw, names

    rng = np.random.default_rng(1)
    qs = [robot.random_configuration(rng) for _ in range(1500)]
    for a, b in srdf_pairs - mine:
        pairs = [(i, j) for i, j in candidate_pairs(Raw) if {names[i], names[j]} == {a, b}]
        least = min(link_distances(robot, Raw, pairs, q).min() for q in qs)
        assert least <= 0.0, (a, b)
    for a, b in mine - srdf_pairs:
        if acm.reasons[(a, b)] != "never":
            continue
        pairs = [(i, j) for i, j in candidate_pairs(Raw) if {names[i], names[j]} == {a, b}]
        least = min(link_distances(robot, Raw, pairs, q).min() for q in qs[:500])
        assert least > 0.005, (a, b)


def test_a_bad_srdf_is_a_clear_error(tmp_path):
    robot = rbfnn.robots.load("paper_2dof")
    bad = tmp_path / "bad.srdf"
    bad.write_text("<robot><disable_collisions link1='nope' link2='link1'/></robot>")
    with pytest.raises(rbfnn.errors.ParameterError, match="names the link 'nope'"):
        read_srdf(bad, robot)
    bad.write_text("<robot>")
    with pytest.raises(rbfnn.errors.ParameterError, match="cannot read the SRDF"):
        read_srdf(bad, robot)


def test_the_floor_check_against_the_joint_origins():
    """UR5's reference of seed 0 from the raw generator (its default before the checked one):
    its joint origins (from the second moving joint on) go below the plane its base stands on,
    and the check's least height is at most theirs (each origin lies within its link's
    geometry)."""
    robot = rbfnn.robots.load("ur5")
    traj = rbfnn.trajectories.FourierTrajectory.random(robot)
    c = check_clearance(robot, traj)
    assert not c.ok and "below the floor" in c.failure()
    t = np.linspace(0, traj.period, 2000, endpoint=False)
    q, _, _ = traj.evaluate(t)
    data = robot.model.createData()
    low = np.inf
    for x in robot.configuration(q):
        pin.forwardKinematics(robot.model, data, x)
        low = min(low, min(data.oMi[j].translation[2] for j in range(2, robot.model.njoints)))
    assert low - c.floor_height < -0.5  # the table of the issue: -0.58 m
    assert c.floor <= low - c.floor_height + 1e-9
    assert c.floor >= low - c.floor_height - 0.15  # within a link's radius of it


def test_the_check_is_safe_between_samples_on_the_urdfs_meshes():
    """Panda's default reference passes; at samples twice as fine as the check's, the URDF's own
    meshes stay at least the reported distances less the sampling's resolution."""
    from rbfnn.experiment import ExperimentConfig, build

    exp = build(ExperimentConfig(robot="panda", controller="pd", duration=1.0))
    robot, traj = exp.robot, exp.trajectory
    geom = collision_geometry(robot)
    acm = generate_acm(robot, geom, samples=2000)
    c = check_clearance(robot, traj, geometry=geom, acm=acm)
    assert c.ok, c.failure()
    raw = robot.geometry("collision")
    names = [robot.model.frames[o.parentFrame].name for o in raw.geometryObjects]

    class Raw:
        model, links = raw, names

    pairs = [(i, j) for i, j in candidate_pairs(Raw) if not acm.allows(names[i], names[j])]
    t = np.linspace(0, traj.period, 2 * c.samples, endpoint=False)
    q, _, _ = traj.evaluate(t)
    least = min(link_distances(robot, Raw, pairs, x).min() for x in robot.configuration(q))
    assert least >= c.self_distance - DELTA


def test_a_link_without_collision_geometry_gets_a_named_stand_in():
    robot = rbfnn.robots.load("z1")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        geom = collision_geometry(robot)
    said = " ".join(str(w.message) for w in caught)
    assert "link01 (from its visual)" in said
    assert geom.stand_ins["link01"] == "visual"


def test_the_registry_says_which_arms_have_no_floor():
    for name in ("paper_2dof", "double_pendulum", "double_pendulum_simple", "chain4"):
        assert rbfnn.robots.load(name).no_floor
    assert rbfnn.robots.load("ur5").no_floor is None
    robot = rbfnn.robots.with_payload(rbfnn.robots.load("double_pendulum"), 0.1)
    assert robot.no_floor  # a copy keeps it


def test_rbfnn_run_reports_and_keeps_the_clearance(tmp_path, capsys):
    import json

    from rbfnn.cli import main

    out = tmp_path / "run"
    code = main(["run", "--robot", "ur5", "--controller", "pd", "--duration", "0.3", "--floor",
                 "-1.0", "--clearance", "0.03,0.004", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    assert "Clearance of the reference:" in text and "Clearance of the path taken:" in text
    run = json.loads((out / "run.json").read_text())
    ref = run["clearance"]["reference"]
    assert ref["floor_height"] == -1.0 and ref["clearance"] == [0.03, 0.004]
    assert run["config"]["floor"] == -1.0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["clearance"]["path"]["samples"] >= 1
    code = main(["run", "--robot", "ur5", "--duration", "0.1", "--no-floor", "--out",
                 str(tmp_path / "b"), "--quiet"])  # fmt: skip
    assert code == 0 and "no floor" in capsys.readouterr().out


def test_surroundings_are_kept_at_the_floors_clearance(tmp_path):
    """A sphere obstacle, against the distance from its centre to the arm's outer polytopes
    computed from their vertices (an upper bound; the polytope's faces make it at most the
    polytope's own radius less)."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.trajectories.surroundings import load_surroundings

    exp = build(ExperimentConfig(robot="panda", controller="pd", duration=1.0))
    robot, traj = exp.robot, exp.trajectory
    cell = tmp_path / "cell.toml"
    cell.write_text('[[sphere]]\nname = "lamp"\nradius = 0.1\ncenter = [0.3, 0.5, 0.6]\n')
    obstacles = load_surroundings(cell)
    c = check_clearance(robot, traj, surroundings=obstacles)
    assert c.surroundings_pair[1] == "lamp"
    geom = collision_geometry(robot)
    q, _, _ = traj.evaluate(np.array([c.surroundings_time]))
    data = robot.model.createData()
    gdata = pin.GeometryData(geom.model)
    pin.forwardKinematics(robot.model, data, robot.configuration(q)[0])
    pin.updateGeometryPlacements(robot.model, data, geom.model, gdata)
    from rbfnn.robots.collision import mesh_points, primitive_points

    upper, radius = np.inf, 0.0
    for k, link in enumerate(geom.links):
        if link != c.surroundings_pair[0]:
            continue
        shape = geom.model.geometryObjects[k].geometry
        P = mesh_points(shape)
        P = primitive_points(shape) if P is None else P  # a box's corners are its vertices
        M = gdata.oMg[k]
        V = P @ M.rotation.T + M.translation
        upper = min(upper, np.linalg.norm(V - [0.3, 0.5, 0.6], axis=1).min() - 0.1)
        radius = max(radius, geom.radius[k])
    assert c.surroundings <= upper + 1e-9
    assert c.surroundings >= upper - radius
    bad = tmp_path / "bad.json"
    bad.write_text('{"box": [{"size": [1, 1], "center": [0, 0, 0]}]}')
    with pytest.raises(rbfnn.errors.ParameterError, match="box 1: 'size' must be 3 finite"):
        load_surroundings(bad)
    bad.write_text('{"cone": []}')
    with pytest.raises(rbfnn.errors.ParameterError, match="only 'box' and 'sphere'"):
        load_surroundings(bad)


def _box_faces(lo, hi):
    """The 12 triangles of an axis-aligned box, as OBJ face lines over 8 new vertices."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return v, tris


@pytest.mark.filterwarnings("ignore:fork")  # the placeholder link has no stand-in
def test_a_pair_whose_hulls_overlap_is_judged_on_its_meshes(tmp_path):
    """A fork on the base (a U: a plate and two prongs 4 cm apart) and a 2 cm pin between the
    prongs, two joints away (a placeholder link between them): the fork's outer polytope fills
    its slot and swallows the pin, but their meshes keep 1 cm, the prongs' distance to the pin
    in closed form. The check measures the pair on its meshes; the polytopes alone overlap."""
    from rbfnn.robots.acm import AllowedCollisions, PairDistances
    from rbfnn.trajectories.clearance import configuration_clearance

    lines, base = [], 1
    for lo, hi in (((-0.05, -0.05, 0.0), (0.05, 0.05, 0.03)),  # plate
                   ((-0.05, -0.05, 0.03), (-0.02, 0.05, 0.1)),  # prongs
                   ((0.02, -0.05, 0.03), (0.05, 0.05, 0.1))):  # fmt: skip
        v, tris = _box_faces(lo, hi)
        lines += [f"v {x} {y} {z}" for x, y, z in v]
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in tris]
        base += len(v)
    (tmp_path / "fork.obj").write_text("\n".join(lines) + "\n")
    inertial = ('<inertial><mass value="0.5"/><origin xyz="0 0 0.06"/><inertia ixx="1e-4" '
                'iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>')  # fmt: skip
    urdf = tmp_path / "fork.urdf"
    urdf.write_text(f"""<robot name="fork">
  <link name="base"><collision><geometry><mesh filename="fork.obj"/></geometry></collision>
  </link>
  <link name="middle"><inertial><mass value="1e-4"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="pin">{inertial}
    <collision><origin xyz="0 0 0.065"/><geometry><box size="0.02 0.02 0.03"/></geometry>
    </collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="middle"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="middle"/><child link="pin"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>
</robot>""")
    robot = rbfnn.robots.load(urdf)
    geom = collision_geometry(robot)
    assert isinstance(geom.model.geometryObjects[0].geometry, coal.ConvexBase)  # the fork's
    dist = PairDistances(robot, geom, [(0, 1)])
    dist.update(np.zeros(2))
    assert dist.least()[0] <= 0.0  # the polytopes: the pin inside the fork's hull
    assert dist.least(refine=0.02)[0] == pytest.approx(0.01, abs=1e-6)
    nothing = AllowedCollisions({})
    _, d = configuration_clearance(robot, np.zeros((1, 2)), floor=None, geometry=geom,
                                   acm=nothing)  # fmt: skip
    assert d[0] == pytest.approx(0.01, abs=1e-6)
    # Turned by 0.3 rad about its own axis, the pin's corners come closer to the prongs:
    # 0.02 - sqrt(2) 0.01 cos(pi / 4 - 0.3), in closed form.
    _, d = configuration_clearance(robot, np.array([[0.0, 0.3]]), floor=None, geometry=geom,
                                   acm=nothing)  # fmt: skip
    assert d[0] == pytest.approx(0.02 - np.sqrt(2) * 0.01 * np.cos(np.pi / 4 - 0.3), abs=1e-6)
    # Over a reference that turns the pin by up to 0.05 rad: on the polytopes alone the check
    # fails; by default ("auto") it is made again on the meshes and passes, its least distance
    # the closed form's at the largest turn.
    from rbfnn.trajectories import FourierTrajectory

    traj = FourierTrajectory(np.zeros(2), [[0.0, 0.05]], [[0.0, 0.0]], 2.0)
    assert not check_clearance(robot, traj, floor=None, geometry=geom, acm=nothing,
                               meshes="never").ok  # fmt: skip
    c = check_clearance(robot, traj, floor=None, geometry=geom, acm=nothing)
    assert c.ok, c.failure()
    worst = 0.02 - np.sqrt(2) * 0.01 * np.cos(np.pi / 4 - 0.05)
    assert worst - DELTA <= c.self_distance <= worst + 1e-4


def test_a_pair_moves_apart_only_by_the_joints_between_its_links():
    """UR5: wrist 1 and wrist 3 move relative to each other by wrist 2 and wrist 3 only; the
    base and the tool by every joint. Each pair's speed bound sums those joints alone."""
    from rbfnn.trajectories.clearance import _pair_paths, _pair_speeds, _reach

    robot = rbfnn.robots.load("ur5")
    geom = collision_geometry(robot)
    obj = {link: k for k, link in enumerate(geom.links)}
    pairs = [(obj["wrist_1_link"], obj["wrist_3_link"]), (obj["base_link"], obj["wrist_3_link"])]
    paths = _pair_paths(robot, geom, pairs)
    np.testing.assert_array_equal(paths, [[0, 0, 0, 0, 1, 1], [1, 1, 1, 1, 1, 1]])
    v = np.array([[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]])
    R = _reach(robot, geom)
    np.testing.assert_allclose(_pair_speeds(paths, v, R), [R[4] + R[5], R.sum()])
