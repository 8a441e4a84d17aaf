"""How close a reference brings an arm to its floor and to itself, guaranteed between samples.

:func:`check_clearance` follows the reference over one period (a quasi-periodic one over its
metrics window: what it guarantees is for that span only, not for the times after it) on the
arm's simplified collision geometry (:mod:`rbfnn.robots.collision`), the pairs that the
allowed-collision matrix leaves (:mod:`rbfnn.robots.acm`), and a floor plane.

**Sampling, and what it guarantees.** No point of the arm moves faster than

    V = max_t sum_j |q'_j(t)| R_j

with ``R_j`` the farthest any geometry beyond joint ``j`` can be from that joint's axis (the
sum of the joint offsets beyond it plus the farthest shape's radius; 1 for a prismatic joint),
``max_t`` taken on 4096 samples a period plus half a sample's step times the same sum over
``|q''_j|``. Where the least distance of the checked pairs at a sample is ``d`` and the floor's
is ``f``, the next sample is ``h = max(min(d - c_self, 2 (f - c_floor)), delta) / V`` later
(conservative advancement): between the two, no pair comes closer than ``min(c_self,
d - delta)`` and no shape closer to the floor than ``min(c_floor, f - delta / 2)``. So a
reference whose sampled distances clear ``c + delta`` clears ``c`` at every instant. Where a
sample is past a clearance the step is its depth instead: the check has failed, and the
reported least distance is within that depth of the least between samples.

**The floor**: by default the plane the base's own geometry stands on (its lowest point), with
the base's geometry and that of the first moving links (their joints' parent is the base) left
out of its check. A distance to the floor is the height of a shape's lowest point above it.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.robots.acm import AllowedCollisions
    from rbfnn.robots.collision import CollisionGeometry

    from .base import PeriodicTrajectory

__all__ = [
    "DELTA",
    "FLOOR_CLEARANCE",
    "SELF_CLEARANCE",
    "Clearance",
    "check_clearance",
    "default_floor",
    "lowest_point",
]

#: The default clearances, m: to the floor and the surroundings, and between checked pairs.
FLOOR_CLEARANCE = 0.02
SELF_CLEARANCE = 0.005
#: The sampling's resolution, m (module notes).
DELTA = 1e-3


@dataclass(frozen=True)
class Clearance:
    """The least distances a reference keeps over its span (see :func:`check_clearance`).

    Attributes
    ----------
    floor : float or None
        Least height of a checked shape above the floor, m (None: no floor).
    floor_time : float
        When, s.
    floor_link : str
        Which link.
    self_distance : float
        Least distance of a checked pair, m (inf: no pair checked).
    self_time : float
    self_pair : tuple of str
        Its two links.
    floor_height : float or None
        The floor's height in the base frame, m.
    clearance : tuple of float
        ``(floor, self)`` clearances asked, m.
    samples : int
    seconds : float
        The check's own time, s.
    """

    floor: float | None
    floor_time: float
    floor_link: str
    self_distance: float
    self_time: float
    self_pair: tuple[str, str]
    floor_height: float | None
    clearance: tuple[float, float]
    samples: int
    seconds: float

    @property
    def ok(self) -> bool:
        """Whether both clearances hold at every instant of the span (module notes)."""
        c_floor, c_self = self.clearance
        floor_ok = self.floor is None or self.floor >= c_floor + DELTA / 2
        return floor_ok and self.self_distance >= c_self + DELTA

    def failure(self) -> str | None:
        """One line naming the time, the link or pair and the distance, or None."""
        c_floor, c_self = self.clearance
        if self.floor is not None and self.floor < c_floor + DELTA / 2:
            return (f"at t = {self.floor_time:.3f} s the link {self.floor_link!r} is "
                    f"{self.floor:.4f} m above the floor (z = {self.floor_height:.4f} m in the "
                    f"base frame), closer than its clearance {c_floor:g} m")  # fmt: skip
        if self.self_distance < c_self + DELTA:
            a, b = self.self_pair
            return (
                f"at t = {self.self_time:.3f} s the links {a!r} and {b!r} are "
                f"{self.self_distance:.4f} m apart, closer than the clearance {c_self:g} m"
            )
        return None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["self_pair"] = list(self.self_pair)
        d["clearance"] = list(self.clearance)
        d["ok"] = self.ok
        return d


def lowest_point(geometry: coal.CollisionGeometry, M: pin.SE3) -> float:
    """The lowest ``z`` of a shape placed at ``M`` (base frame), m, in closed form."""
    R, t = np.asarray(M.rotation), np.asarray(M.translation)
    rz = R[2]
    if isinstance(geometry, coal.ConvexBase):
        P = np.asarray(geometry.points())
        return float((P @ rz).min() + t[2])
    if isinstance(geometry, coal.Sphere):
        return float(t[2] - geometry.radius)
    if isinstance(geometry, coal.Box):
        return float(t[2] - np.abs(rz) @ np.asarray(geometry.halfSide))
    if isinstance(geometry, coal.Capsule):
        return float(t[2] - abs(rz[2]) * geometry.halfLength - geometry.radius)
    if isinstance(geometry, (coal.Cylinder, coal.Cone)):
        # A cone lies within its base's cylinder.
        side = math.sqrt(max(0.0, 1.0 - rz[2] ** 2))
        return float(t[2] - abs(rz[2]) * geometry.halfLength - geometry.radius * side)
    if isinstance(geometry, coal.Ellipsoid):
        return float(t[2] - np.linalg.norm(rz * np.asarray(geometry.radii)))
    if isinstance(geometry, coal.BVHModelBase):
        P = np.asarray(geometry.vertices())
        return float((P @ rz).min() + t[2])
    raise ParameterError(f"No lowest point for a shape of type {type(geometry).__name__}.")


def _floor_exempt(robot: Robot, geometry: CollisionGeometry) -> np.ndarray:
    """(n,) bool: shapes on the base or on a first moving link (their joint's parent is 0)."""
    parents = robot.model.parents
    return np.array([o.parentJoint == 0 or parents[o.parentJoint] == 0
                     for o in geometry.model.geometryObjects])  # fmt: skip


def default_floor(robot: Robot, geometry: CollisionGeometry) -> float:
    """The plane the base's own geometry stands on: its lowest point, m (base frame); 0 where
    the base has no geometry."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, pin.neutral(robot.model))
    gdata = pin.GeometryData(geometry.model)
    pin.updateGeometryPlacements(robot.model, data, geometry.model, gdata)
    z = [lowest_point(o.geometry, gdata.oMg[k])
         for k, o in enumerate(geometry.model.geometryObjects) if o.parentJoint == 0]  # fmt: skip
    z = [v for v in z if math.isfinite(v)]
    return min(z) if z else 0.0


def _reach(robot: Robot, geometry: CollisionGeometry) -> np.ndarray:
    """``R_j`` per velocity DOF (module notes), m (1 on a prismatic joint)."""
    model = robot.model
    nj = model.njoints
    # The farthest shape on each joint's body from that joint's origin, then down the tree.
    own = np.zeros(nj)
    for o, r in zip(geometry.model.geometryObjects, geometry.radius, strict=True):
        own[o.parentJoint] = max(own[o.parentJoint],
                                 float(np.linalg.norm(o.placement.translation)) + r)  # fmt: skip
    reach = own.copy()
    for j in range(nj - 1, 0, -1):
        p = model.parents[j]
        if p > 0:
            reach[p] = max(reach[p], float(np.linalg.norm(model.jointPlacements[j].translation))
                           + reach[j])  # fmt: skip
    out = np.ones(robot.nv)
    from rbfnn.robots.robot import is_prismatic

    for j in range(1, nj):
        jm = model.joints[j]
        if jm.nv == 1 and not is_prismatic(jm):
            out[jm.idx_v] = reach[j]
    return out


def check_clearance(
    robot: Robot,
    traj: PeriodicTrajectory,
    *,
    floor: float | str | None = "auto",
    clearance: tuple[float, float] = (FLOOR_CLEARANCE, SELF_CLEARANCE),
    geometry: CollisionGeometry | None = None,
    acm: AllowedCollisions | None = None,
) -> Clearance:
    """The least distances of the reference to the floor and between the arm's checked pairs.

    Parameters
    ----------
    robot : Robot
    traj : PeriodicTrajectory
        Checked over its period (a quasi-periodic one: over its metrics window).
    floor : float, "auto" or None
        The floor's height in the base frame, m; ``"auto"``: :func:`default_floor`; None: none.
    clearance : (float, float)
        To the floor and between pairs, m.
    geometry : CollisionGeometry, optional
        Default :func:`rbfnn.robots.collision.collision_geometry` of ``robot``.
    acm : AllowedCollisions, optional
        Default :func:`rbfnn.robots.acm.generate_acm` (with the self clearance).

    Returns
    -------
    Clearance
    """
    from rbfnn.robots.acm import candidate_pairs, generate_acm
    from rbfnn.robots.collision import collision_geometry

    c_floor, c_self = (float(c) for c in clearance)
    if not (c_floor >= 0 and c_self >= 0 and math.isfinite(c_floor + c_self)):
        raise ParameterError(
            f"The 'clearance' of check_clearance must be two distances >= 0, m (floor, self). "
            f"Got {clearance!r} instead."
        )
    started = time.perf_counter()
    geometry = collision_geometry(robot) if geometry is None else geometry
    acm = generate_acm(robot, geometry, clearance=c_self) if acm is None else acm
    links = geometry.links
    pairs = [(i, j) for i, j in candidate_pairs(geometry) if not acm.allows(links[i], links[j])]
    floor_z = default_floor(robot, geometry) if floor == "auto" else floor
    floor_z = None if floor_z is None else float(floor_z)
    span = float(traj.period if traj.repeats else traj.window)
    # The fastest point's speed bound (module notes).
    R = _reach(robot, geometry)
    K = 4096
    t_dense = np.arange(K) * (span / K)
    _, v, a = traj.evaluate(t_dense)
    V = float((np.abs(v) @ R).max() + 0.5 * (span / K) * (np.abs(a) @ R).max())
    V = max(V, 1e-9)
    gm = geometry.model
    gm.removeAllCollisionPairs()
    for i, j in pairs:
        gm.addCollisionPair(pin.CollisionPair(i, j))
    gdata = pin.GeometryData(gm)
    model, data = robot.model, robot.model.createData()
    exempt = _floor_exempt(robot, geometry)
    watched = np.flatnonzero(~exempt).tolist() if floor_z is not None else []
    objs = gm.geometryObjects
    best_self, best_floor = (math.inf, 0.0, ("", "")), (math.inf, 0.0, "")
    t, n = 0.0, 0
    while t < span:
        q, _, _ = traj.evaluate(np.array([t]))
        x = robot.configuration(q)[0]
        n += 1
        d = math.inf
        if pairs:
            pin.computeDistances(model, data, gm, gdata, x)
            dist = np.array([r.min_distance for r in gdata.distanceResults])
            k = int(np.argmin(dist))
            d = float(dist[k])
            if d < best_self[0]:
                i, j = pairs[k]
                best_self = (d, t, (links[i], links[j]))
        else:
            pin.forwardKinematics(model, data, x)
        f = math.inf
        if len(watched):
            pin.updateGeometryPlacements(model, data, gm, gdata)
            heights = [lowest_point(objs[k].geometry, gdata.oMg[k]) - floor_z for k in watched]
            k = int(np.argmin(heights))
            f = float(heights[k])
            if f < best_floor[0]:
                best_floor = (f, t, links[watched[k]])
        margin = min(d - c_self, 2.0 * (f - c_floor))
        # Past a clearance the step is the depth: the check has failed, and a deeper point
        # between samples is at most that much deeper.
        t += max(abs(margin), DELTA) / V
    return Clearance(
        floor=None if floor_z is None else best_floor[0],
        floor_time=best_floor[1],
        floor_link=best_floor[2],
        self_distance=best_self[0],
        self_time=best_self[1],
        self_pair=best_self[2],
        floor_height=floor_z,
        clearance=(c_floor, c_self),
        samples=n,
        seconds=time.perf_counter() - started,
    )
