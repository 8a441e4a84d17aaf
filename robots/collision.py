"""Collision geometry for checks: the URDF's shapes, simplified so that a check is cheap and safe.

A URDF's collision meshes are often the visual ones (SO-101's have 399,000 triangles), and a
distance query over all of an arm's pairs then costs milliseconds a sample. The check needs a
bound, not the mesh: each mesh is replaced by an **outer polytope**, the intersection of the
half-spaces that support it in :data:`DIRECTIONS` fixed directions (a k-DOP, its faces at the
mesh's extreme points). It contains the mesh, so a distance between two of them is never more
than the meshes' distance; it exceeds the mesh by at most ``R (sec theta - 1)``, ``R`` the
mesh's radius about its centre and ``theta`` the largest angle from any direction to the
nearest of the set (:func:`direction_gap`; 3.6 mm on a 10 cm link with the default set). Boxes,
cylinders, spheres and capsules are kept as they are: coal's distances between them are exact.

A moving link with mass but no collision geometry gets a stand-in, with a warning naming it:
the outer polytope of its visual meshes, or failing that the box of its inertia (the uniform
box with the link's mass and principal moments). Distances come from Pinocchio's geometry
model and coal (``pin.computeDistances``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError

if TYPE_CHECKING:
    from .robot import Robot

__all__ = [
    "DIRECTIONS",
    "CollisionGeometry",
    "collision_geometry",
    "convex_shape",
    "mesh_points",
    "primitive_points",
    "direction_gap",
    "outer_polytope",
    "support_directions",
]

#: Support directions of each mesh's outer polytope.
DIRECTIONS = 98
#: An inertia whose uniform box is lighter than this, kg/m^3, is a placeholder (foam is about
#: 30-100, and a URDF's default 1e-4 kg with 1e-5 kg m^2 makes a 0.8 m box of 2e-4 kg/m^3):
#: it gives no stand-in.
MIN_DENSITY = 100.0
#: Shapes coal measures exactly, kept as the URDF gives them.
PRIMITIVES = (coal.Box, coal.Cylinder, coal.Sphere, coal.Capsule, coal.Ellipsoid, coal.Cone)


def support_directions(k: int = DIRECTIONS) -> np.ndarray:
    """``k`` unit directions spread over the sphere (a Fibonacci lattice), shape (k, 3), with the
    six axis directions among them (a box's faces are then exact)."""
    if k < 6:
        raise ParameterError(f"The number of support directions must be at least 6. Got {k}.")
    axes = np.vstack([np.eye(3), -np.eye(3)])
    n = k - 6
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / max(n, 1)
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    r = np.sqrt(np.clip(1.0 - z**2, 0.0, None))
    fib = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    return np.vstack([axes, fib])


def direction_gap(directions: np.ndarray, probes: int = 20000, seed: int = 0) -> float:
    """The largest angle from a unit vector to the nearest of ``directions``, rad (estimated on
    ``probes`` random unit vectors)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(probes, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cos = (u @ directions.T).max(axis=1)
    return float(np.arccos(np.clip(cos.min(), -1.0, 1.0)))


def outer_polytope(points: np.ndarray, directions: np.ndarray | None = None) -> np.ndarray:
    """The vertices of the outer polytope of ``points`` (n, 3): the intersection of the
    half-spaces ``d . x <= max_p d . p`` over ``directions`` (k, 3). It contains the points'
    convex hull. A flat or degenerate set is thickened by 1e-6 of its size, so that the
    polytope has an interior."""
    from scipy.spatial import HalfspaceIntersection

    D = support_directions() if directions is None else np.asarray(directions, float)
    P = np.asarray(points, dtype=float)
    size = float(np.ptp(P, axis=0).max()) if len(P) else 0.0
    h = (P @ D.T).max(axis=0) + max(1e-6 * size, 1e-9)
    centre = P.mean(axis=0)
    # Each support plane is at least the thickening away from the points' mean.
    hs = HalfspaceIntersection(np.hstack([D, -h[:, None]]), centre)
    V = hs.intersections
    return np.unique(np.round(V, 12), axis=0)


def convex_shape(vertices: np.ndarray) -> coal.ConvexBase:
    """coal's convex hull of ``vertices`` (n, 3), m."""
    vec = coal.StdVec_Vec3s()
    for p in vertices:
        vec.append(np.asarray(p, dtype=float))
    return coal.Convex.convexHull(vec, False, "")


def mesh_points(geometry: coal.CollisionGeometry) -> np.ndarray | None:
    """A mesh's or a convex's points (n, 3) in its own frame, m; None for a primitive."""
    if isinstance(geometry, coal.BVHModelBase):
        return np.asarray(geometry.vertices(), dtype=float)
    if isinstance(geometry, coal.ConvexBase):
        return np.asarray(geometry.points(), dtype=float)
    return None


@dataclass
class CollisionGeometry:
    """An arm's geometry for checks (see the module's notes).

    Attributes
    ----------
    model : pinocchio.GeometryModel
        The simplified shapes, one per URDF collision element (and stand-ins), on the
        reduced model's joints.
    links : list of str
        The URDF link each object belongs to.
    radius : numpy.ndarray, shape (n,)
        Each object's radius about its placement's origin, m.
    stand_ins : dict of str to str
        Links given a stand-in, and what it was fitted to (``"visual"`` or ``"inertia"``).
    gap : float
        The direction set's largest angle, rad (the bound of the module's notes).
    """

    model: pin.GeometryModel
    links: list[str]
    radius: np.ndarray
    stand_ins: dict[str, str] = field(default_factory=dict)
    gap: float = 0.0

    def __len__(self) -> int:
        return self.model.ngeoms


def _link_of(robot: Robot, frame: int) -> str:
    return robot.model.frames[frame].name


def _radius(geometry: coal.CollisionGeometry) -> float:
    """The largest distance from the shape's frame origin to a point of it, m."""
    pts = mesh_points(geometry)
    if pts is None:
        pts = primitive_points(geometry)
    return float(np.linalg.norm(pts, axis=1).max()) if len(pts) else 0.0


def collision_geometry(robot: Robot, directions: int = DIRECTIONS) -> CollisionGeometry:
    """The robot's collision geometry, simplified for checks (module notes).

    Parameters
    ----------
    robot : Robot
        With its URDF (meshes resolved through ``package_dirs``).
    directions : int
        Support directions of each outer polytope.

    Returns
    -------
    CollisionGeometry
    """
    D = support_directions(directions)
    src = robot.geometry("collision")
    out = pin.GeometryModel()
    links: list[str] = []
    radius: list[float] = []
    for obj in src.geometryObjects:
        geo = obj.geometry
        pts = None if isinstance(geo, PRIMITIVES) else mesh_points(geo)
        if pts is not None and len(pts) >= 4:
            geo = convex_shape(outer_polytope(pts, D))
        _add(out, obj.name, obj.parentJoint, obj.parentFrame, obj.placement, geo)
        links.append(_link_of(robot, obj.parentFrame))
        radius.append(_radius(geo))
    stand_ins = _stand_ins(robot, out, links, radius, D)
    return CollisionGeometry(out, links, np.array(radius), stand_ins, direction_gap(D))


def _add(model: pin.GeometryModel, name: str, joint: int, frame: int, placement: pin.SE3,
         geometry: coal.CollisionGeometry) -> None:  # fmt: skip
    obj = pin.GeometryObject(name, joint, frame, placement, geometry)
    model.addGeometryObject(obj)


def _stand_ins(robot: Robot, out: pin.GeometryModel, links: list[str], radius: list[float],
               D: np.ndarray) -> dict[str, str]:  # fmt: skip
    """Stand-ins for the moving links with mass and no collision geometry (module notes)."""
    model = robot.model
    massive = _massive_links(robot.xml or "")
    body = pin.FrameType.BODY
    missing = [f for f, fr in enumerate(model.frames)
               if fr.type == body and fr.parentJoint != 0 and fr.name in massive
               and fr.name not in links]  # fmt: skip
    done: dict[str, str] = {}
    if not missing:
        return done
    try:
        visual = robot.geometry("visual")
    except Exception:  # a link whose visual meshes do not load falls back to its inertia
        visual = None
    for f_id in missing:
        frame = model.frames[f_id]
        pts = []
        for obj in visual.geometryObjects if visual is not None else ():
            if obj.parentFrame != f_id:
                continue
            p = mesh_points(obj.geometry)
            p = primitive_points(obj.geometry) if p is None else p
            M = obj.placement
            pts.append(p @ np.asarray(M.rotation).T + np.asarray(M.translation))
        pts = [p for p in pts if len(p)]
        if pts:
            geo = convex_shape(outer_polytope(np.vstack(pts), D))
            placement, how = pin.SE3.Identity(), "visual"
        else:
            geo, local = _inertia_box(massive[frame.name])
            sides = 2.0 * np.asarray(geo.halfSide)
            if massive[frame.name].mass / float(np.prod(sides)) < MIN_DENSITY:
                done[frame.name] = "nothing: its inertia is a placeholder"
                continue
            placement, how = frame.placement * local, "inertia"
        _add(out, f"{frame.name}_stand_in", frame.parentJoint, f_id, placement, geo)
        links.append(frame.name)
        radius.append(_radius(geo) + float(np.linalg.norm(placement.translation)))
        done[frame.name] = how
    warnings.warn(stand_in_message(robot.name, done), stacklevel=3)
    return done


def stand_in_message(name: str, done: dict[str, str]) -> str:
    """The warning that names the links given a stand-in, and what it was fitted to."""
    said = [f"{k} ({v})" if v.startswith("nothing") else f"{k} (from its {v})"
            for k, v in done.items()]  # fmt: skip
    return (f"{name}: link(s) with mass but no collision geometry get a stand-in for the "
            "clearance check: " + ", ".join(said) + ".")  # fmt: skip


def _massive_links(xml: str) -> dict[str, pin.Inertia]:
    """The URDF's links with a positive mass and no ``<collision>``: their inertia in the link's
    frame."""
    from lxml import etree

    if not xml:
        return {}
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    root = etree.fromstring(xml.encode(), parser=parser)
    out = {}
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if link.find("collision") is not None or inertial is None:
            continue
        mass = inertial.find("mass")
        m = float(mass.get("value", 0)) if mass is not None else 0.0
        if not m > 0:
            continue
        origin = inertial.find("origin")
        xyz = np.array((origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split(),
                       float)  # fmt: skip
        rpy = np.array((origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split(),
                       float)  # fmt: skip
        el = inertial.find("inertia")
        g = {k: float(el.get(k, 0)) if el is not None else 0.0
             for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}  # fmt: skip
        Ic = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]],
                       [g["ixz"], g["iyz"], g["izz"]]])  # fmt: skip
        R = pin.rpy.rpyToMatrix(*rpy)
        out[link.get("name")] = pin.Inertia(m, xyz, R @ Ic @ R.T)
    return out


def primitive_points(geometry: coal.CollisionGeometry) -> np.ndarray:
    """Points whose outer polytope bounds a primitive: its local bounding box's corners."""
    geometry.computeLocalAABB()
    lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all() and np.ptp([lo, hi]) < 1e3):
        return np.zeros((0, 3))  # a plane or a half-space: no bound
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])  # fmt: skip


def _inertia_box(inertia: pin.Inertia) -> tuple[coal.Box, pin.SE3]:
    """The uniform box with the body's mass and principal moments, and its placement at the
    centre of mass along the principal axes (in the link's frame)."""
    m = float(inertia.mass)
    w, R = np.linalg.eigh(np.asarray(inertia.inertia))
    # I1 = m (b^2 + c^2) / 12 ...: the box's squared sides from the principal moments.
    s2 = 6.0 * (w.sum() - 2.0 * w) / m
    sides = np.sqrt(np.clip(s2, 1e-8, None))
    if np.linalg.det(R) < 0:
        R[:, 0] = -R[:, 0]
    return coal.Box(*sides), pin.SE3(R, np.asarray(inertia.lever))
