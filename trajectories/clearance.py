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
d - delta)`` and no shape closer to the floor than ``min(c_floor, f - delta / 2)``. Each pair
has its own bound too, ``V_p``, the same sum over the joints between its two objects and their
common ancestor only (the distance of two bodies changes only with their relative pose, and in
that ancestor's frame each point moves by its own chain's joints): the pairs' part of the step
is ``min_p max(d_p - c_self, delta) / V_p`` (:meth:`~rbfnn.robots.acm.PairDistances.time_to`),
never shorter than the single bound's. A wrist's parts that keep a few millimetres apart are
then followed at the wrist's speed, not at the speed of the arm's tip. So a
reference whose sampled distances clear ``c + delta`` clears ``c`` at every instant. Where a
sample is past a clearance the step is its depth instead: the check has failed, and the
reported least distance is within that depth of the least between samples.

**Pairs on their meshes.** The polytopes bound the meshes from outside and fill their
concavities. Where the check on the polytopes fails, it is made again with a pair whose
polytopes come within the self-clearance plus ``delta`` measured on the URDF's own collision
meshes (:class:`~rbfnn.robots.acm.PairDistances`), each pair at its own speed bound ``V_p``
(``meshes="auto"``; ``"never"`` and ``"always"`` make one of the two), so a link that wraps
around its neighbour is judged by its shape, not by its hull. Either passing is a guarantee
on the meshes; a reference whose polytopes keep clear is judged as before, and its arm never
loads its meshes.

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
from rbfnn.validation import check_choice

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.robots.acm import AllowedCollisions
    from rbfnn.robots.collision import CollisionGeometry

    from .base import PeriodicTrajectory
    from .surroundings import Obstacle

__all__ = [
    "NearShapes",
    "near_shapes",
    "path_clearance",
    "DELTA",
    "FLOOR_CLEARANCE",
    "SELF_CLEARANCE",
    "Clearance",
    "check_clearance",
    "configuration_clearance",
    "default_floor",
    "lowest_point",
]

#: The default clearances, m: to the floor and the surroundings, and between checked pairs.
FLOOR_CLEARANCE = 0.02
SELF_CLEARANCE = 0.005
#: The sampling's resolution, m (module notes).
DELTA = 1e-3
#: How a check uses the meshes (:func:`check_clearance`).
MESHES = ("auto", "never", "always")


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
    surroundings : float or None
        Least distance of a moving link to an obstacle of the surroundings, m (None: none).
    surroundings_time : float
    surroundings_pair : tuple of str
        The link and the obstacle.
    seconds : float
        The call's time, s (building the geometry and the matrix included, where they were
        not in the cache).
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
    surroundings: float | None = None
    surroundings_time: float = 0.0
    surroundings_pair: tuple[str, str] = ("", "")

    @property
    def ok(self) -> bool:
        """Whether both clearances hold at every instant of the span (module notes)."""
        c_floor, c_self = self.clearance
        floor_ok = self.floor is None or self.floor >= c_floor + DELTA / 2
        cell_ok = self.surroundings is None or self.surroundings >= c_floor + DELTA / 2
        return floor_ok and cell_ok and self.self_distance >= c_self + DELTA

    def failure(self) -> str | None:
        """One line naming the time, the link or pair and the distance, or None."""
        c_floor, c_self = self.clearance
        if self.floor is not None and self.floor < c_floor + DELTA / 2:
            where = (f"{self.floor:.4f} m above" if self.floor >= 0
                     else f"{-self.floor:.4f} m below")  # fmt: skip
            return (f"at t = {self.floor_time:.3f} s the link {self.floor_link!r} is {where} "
                    f"the floor (z = {self.floor_height:.4f} m in the base frame); its "
                    f"clearance is {c_floor:g} m")  # fmt: skip
        if self.surroundings is not None and self.surroundings < c_floor + DELTA / 2:
            link, obstacle = self.surroundings_pair
            return (f"at t = {self.surroundings_time:.3f} s the link {link!r} is "
                    f"{self.surroundings:.4f} m from the obstacle {obstacle!r}; its clearance "
                    f"is {c_floor:g} m")  # fmt: skip
        if self.self_distance < c_self + DELTA:
            a, b = self.self_pair
            closer = (
                f"closer than the clearance {c_self:g} m" if self.self_distance < c_self
                else f"within the sampling's resolution {DELTA:g} m of the clearance {c_self:g} m"
            )  # fmt: skip
            return (
                f"at t = {self.self_time:.3f} s the links {a!r} and {b!r} are "
                f"{self.self_distance:.4f} m apart, {closer}"
            )
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able; a distance with nothing to measure (no pair checked, no shape above the
        floor's exemptions) is None."""
        d = asdict(self)
        for k in ("floor", "self_distance", "surroundings"):
            if d[k] is not None and not math.isfinite(d[k]):
                d[k] = None
        d["self_pair"] = list(self.self_pair)
        d["surroundings_pair"] = list(self.surroundings_pair)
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


def _clearances(clearance, owner: str) -> tuple[float, float]:
    """``(floor, self)`` clearances, m, checked."""
    try:
        c_floor, c_self = (float(c) for c in clearance)
    except (TypeError, ValueError):
        c_floor = c_self = math.nan
    if not (c_floor >= 0 and c_self >= 0 and math.isfinite(c_floor + c_self)):
        raise ParameterError(
            f"The 'clearance' of {owner} must be two distances >= 0, m (floor, self). Got "
            f"{clearance!r} instead."
        )
    return c_floor, c_self


def _model(robot, geometry, acm, c_self: float):
    """The check's geometry and allowed-collision matrix: those given, else the cached ones
    (:func:`~rbfnn.robots.collision_cache.clearance_model`), or a matrix generated for a
    geometry given without one."""
    from rbfnn.robots.acm import generate_acm
    from rbfnn.robots.collision_cache import clearance_model

    if geometry is None:
        geometry, cached = clearance_model(robot, clearance=c_self)
        acm = cached if acm is None else acm
    acm = generate_acm(robot, geometry, clearance=c_self) if acm is None else acm
    return geometry, acm


def _setup(robot, floor, clearance, geometry, acm, owner):
    """The checked geometry, its pairs, the floor's height and the clearances, checked."""
    from rbfnn.robots.acm import candidate_pairs

    c_floor, c_self = _clearances(clearance, owner)
    geometry, acm = _model(robot, geometry, acm, c_self)
    links = geometry.links
    pairs = [(i, j) for i, j in candidate_pairs(geometry) if not acm.allows(links[i], links[j])]
    if isinstance(floor, str):
        if floor != "auto":
            raise ParameterError(
                f"The 'floor' of {owner} must be a height in m, 'auto' or None. Got {floor!r} "
                "instead."
            )
        floor = None if robot.no_floor else default_floor(robot, geometry)
    floor_z = None if floor is None else float(floor)
    return geometry, pairs, floor_z, (c_floor, c_self)


class _Follower:
    """Distances along a motion: the checked pairs' least and the floor's (module notes)."""

    def __init__(self, robot, geometry, pairs, floor_z, obstacles=(), refine=None,
                 clearance=None, speeds=None):  # fmt: skip
        from rbfnn.robots.acm import PairDistances

        self.robot, self.geometry, self.pairs, self.floor_z = robot, geometry, pairs, floor_z
        #: Pairs whose polytopes come within this distance are measured on their meshes.
        self.refine = refine
        #: With each pair's speed bound (npairs,), m/s, :meth:`at` also gives the time before
        #: a pair could lose its margin (:func:`_step`).
        self.clearance, self.speeds = clearance, speeds
        self.h_self: float | None = None
        self.obstacles = list(obstacles)
        self._cells = [coal.Transform3s(ob.placement.rotation, ob.placement.translation)
                       for ob in self.obstacles]  # fmt: skip
        self.moving = [k for k, o in enumerate(geometry.model.geometryObjects)
                       if o.parentJoint != 0]  # fmt: skip
        self.dist = PairDistances(robot, geometry, pairs)
        exempt = _floor_exempt(robot, geometry)
        self.watched = np.flatnonzero(~exempt).tolist() if floor_z is not None else []
        self.best_self = (math.inf, 0.0, ("", ""))
        self.best_floor = (math.inf, 0.0, "")
        self.best_cell = (math.inf, 0.0, ("", ""))
        self.samples = 0

    def heights(self) -> np.ndarray:
        """(len(watched),) each watched shape's height above the floor at the last update, m."""
        objs, oMg = self.geometry.model.geometryObjects, self.dist.gdata.oMg
        return np.array([lowest_point(objs[k].geometry, oMg[k]) - self.floor_z
                         for k in self.watched])  # fmt: skip

    def cells(self) -> np.ndarray:
        """(len(obstacles), len(moving)) each moving shape's distance to each obstacle at the
        last update, m."""
        objs, oMg = self.geometry.model.geometryObjects, self.dist.gdata.oMg
        req = coal.DistanceRequest()
        out = np.empty((len(self.obstacles), len(self.moving)))
        placed = [coal.Transform3s(oMg[k].rotation, oMg[k].translation) for k in self.moving]
        for o, (ob, To) in enumerate(zip(self.obstacles, self._cells, strict=True)):
            for m, (k, Tk) in enumerate(zip(self.moving, placed, strict=True)):
                out[o, m] = coal.distance(ob.shape, To, objs[k].geometry, Tk, req,
                                          coal.DistanceResult())  # fmt: skip
        return out

    def at(self, t: float, x: np.ndarray) -> tuple[float, float]:
        """The least pair distance and the least of the floor's height and the surroundings'
        distance at configuration ``x`` (time ``t``)."""
        links = self.geometry.links
        self.samples += 1
        self.dist.update(x)
        d, k = self.dist.least(refine=self.refine)
        if k >= 0 and d < self.best_self[0]:
            i, j = self.pairs[k]
            self.best_self = (d, t, (links[i], links[j]))
        if self.speeds is not None:
            self.h_self = self.dist.time_to(self.clearance[1], self.speeds, self.refine, DELTA)
        f = math.inf
        if self.watched:
            h = self.heights()
            k = int(np.argmin(h))
            f = float(h[k])
            if f < self.best_floor[0]:
                self.best_floor = (f, t, links[self.watched[k]])
        if self.obstacles:
            c = self.cells()
            o, m = np.unravel_index(int(np.argmin(c)), c.shape)
            if c[o, m] < self.best_cell[0]:
                self.best_cell = (float(c[o, m]), t, (links[self.moving[m]],
                                                      self.obstacles[o].name))  # fmt: skip
            f = min(f, float(c[o, m]))
        return d, f

    def report(self, clearance, started) -> Clearance:
        return Clearance(
            floor=None if self.floor_z is None else self.best_floor[0],
            floor_time=self.best_floor[1],
            floor_link=self.best_floor[2],
            self_distance=self.best_self[0],
            self_time=self.best_self[1],
            self_pair=self.best_self[2],
            floor_height=self.floor_z,
            clearance=tuple(clearance),
            samples=self.samples,
            seconds=time.perf_counter() - started,
            surroundings=self.best_cell[0] if self.obstacles else None,
            surroundings_time=self.best_cell[1],
            surroundings_pair=self.best_cell[2],
        )


def _refine(clearance: tuple[float, float]) -> float:
    """Pairs whose polytopes come within this distance of each other, m, are measured on their
    meshes (:class:`~rbfnn.robots.acm.PairDistances`): the self-clearance plus the sampling's
    resolution, within which a pair's distance sets the step."""
    return clearance[1] + DELTA


def _step(d: float, f: float, clearance: tuple[float, float], V: float,
          h_self: float | None = None) -> float:  # fmt: skip
    """The time to the next sample (module notes). Past a clearance the step is the depth: the
    check has failed, and a deeper point between samples is at most that much deeper. With
    ``h_self``, the pairs' own bound (:meth:`~rbfnn.robots.acm.PairDistances.time_to`), the
    pairs' part of the step is that bound."""
    c_floor, c_self = clearance
    margin = min(d - c_self, 2.0 * (f - c_floor))
    if h_self is None or margin < 0:
        return max(abs(margin), DELTA) / V
    return min(h_self, max(2.0 * (f - c_floor), DELTA) / V)


def _pair_paths(robot: Robot, geometry: CollisionGeometry, pairs) -> np.ndarray:
    """(npairs, nv) 0/1: the velocity DOFs whose motion moves a pair's two objects relative to
    each other, the joints between each object and their common ancestor."""
    model = robot.model
    chains = {}
    out = np.zeros((len(pairs), robot.nv))
    objs = geometry.model.geometryObjects
    for p, (i, j) in enumerate(pairs):
        for o in (i, j):
            jo = objs[o].parentJoint
            if jo not in chains:
                chains[jo] = {int(x) for x in model.supports[jo]} - {0}
        for jt in chains[objs[i].parentJoint] ^ chains[objs[j].parentJoint]:
            jm = model.joints[jt]
            out[p, jm.idx_v : jm.idx_v + jm.nv] = 1.0
    return out


def _pair_speeds(paths: np.ndarray, v: np.ndarray, R: np.ndarray,
                 a: np.ndarray | None = None, h: float = 0.0) -> np.ndarray:  # fmt: skip
    """(npairs,) each pair's bound of how fast its distance changes, m/s: ``max_t sum_j |q'_j|
    R_j`` over its path's DOFs (the two objects' speeds in their common ancestor's frame),
    plus ``h / 2`` times the same over ``|q''_j|``: (K, nv) samples ``v`` and ``a``."""
    Vp = (np.abs(v) * R) @ paths.T
    out = Vp.max(axis=0) if len(Vp) else np.zeros(len(paths))
    if a is not None:
        out = out + 0.5 * h * ((np.abs(a) * R) @ paths.T).max(axis=0)
    return np.maximum(out, 1e-9)


def check_clearance(
    robot: Robot,
    traj: PeriodicTrajectory,
    *,
    floor: float | str | None = "auto",
    clearance: tuple[float, float] = (FLOOR_CLEARANCE, SELF_CLEARANCE),
    geometry: CollisionGeometry | None = None,
    acm: AllowedCollisions | None = None,
    surroundings: list[Obstacle] | None = None,
    stop: bool = False,
    meshes: str = "auto",
) -> Clearance:
    """The least distances of the reference to the floor and between the arm's checked pairs.

    Parameters
    ----------
    robot : Robot
    traj : PeriodicTrajectory
        Checked over its period (a quasi-periodic one: over its metrics window).
    floor : float, "auto" or None
        The floor's height in the base frame, m; ``"auto"``: :func:`default_floor`, or none
        where the arm has none by default (:attr:`rbfnn.Robot.no_floor`); None: none.
    clearance : (float, float)
        To the floor and between pairs, m.
    geometry : CollisionGeometry, optional
        Default the cached one of :func:`rbfnn.robots.collision_cache.clearance_model`.
    acm : AllowedCollisions, optional
        Default the same call's generated matrix (with the self clearance).
    surroundings : list of Obstacle, optional
        Boxes and spheres of the arm's cell (:func:`~.surroundings.load_surroundings`), kept
        at the floor's clearance from every moving link.
    stop : bool
        Stop at the first sample past a clearance: the result then fails, and its distances
        are those up to that sample (a search that needs only the verdict).
    meshes : {"auto", "never", "always"}
        ``"never"``: the polytopes only, every pair at the arm's one speed bound ``V``.
        ``"always"``: near pairs on their meshes, each pair at its own bound ``V_p`` (module
        notes). ``"auto"``: the first, and where it fails the second (either passing is a
        guarantee on the meshes: the polytopes contain them).

    Returns
    -------
    Clearance
    """
    check_choice(meshes, "meshes", "check_clearance", MESHES)
    if meshes == "auto":
        kw = {"floor": floor, "clearance": clearance, "geometry": geometry, "acm": acm,
              "surroundings": surroundings, "stop": stop}  # fmt: skip
        coarse = check_clearance(robot, traj, meshes="never", **kw)
        return coarse if coarse.ok else check_clearance(robot, traj, meshes="always", **kw)
    started = time.perf_counter()
    geometry, pairs, floor_z, clear = _setup(robot, floor, clearance, geometry, acm,
                                              "check_clearance")  # fmt: skip
    fine = meshes == "always"
    span = float(traj.period if traj.repeats else traj.window)
    # The fastest point's speed bound (module notes).
    R = _reach(robot, geometry)
    K = 4096
    _, v, a = traj.evaluate(np.arange(K) * (span / K))
    V = max(float((np.abs(v) @ R).max() + 0.5 * (span / K) * (np.abs(a) @ R).max()), 1e-9)
    speeds = _pair_speeds(_pair_paths(robot, geometry, pairs), v, R, a, span / K) if fine else None
    follow = _Follower(robot, geometry, pairs, floor_z, surroundings or (),
                       _refine(clear) if fine else None, clear, speeds)  # fmt: skip
    t = 0.0
    while t < span:
        q, _, _ = traj.evaluate(np.array([t]))
        d, f = follow.at(t, robot.configuration(q)[0])
        if stop and (d < clear[1] or f < clear[0]):
            break
        t += _step(d, f, clear, V, follow.h_self)
    return follow.report(clear, started)


def configuration_clearance(
    robot: Robot,
    Q: np.ndarray,
    *,
    floor: float | str | None = "auto",
    clearance: tuple[float, float] = (FLOOR_CLEARANCE, SELF_CLEARANCE),
    geometry: CollisionGeometry | None = None,
    acm: AllowedCollisions | None = None,
    surroundings: list[Obstacle] | None = None,
    meshes: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Each configuration's least floor (and surroundings) distance and least pair distance.

    Parameters
    ----------
    robot : Robot
    Q : numpy.ndarray, shape (K, nq)
        Configurations.
    floor, clearance, geometry, acm, surroundings
        As :func:`check_clearance` takes them.
    meshes : {"auto", "never", "always"}
        ``"never"``: the polytopes only; else near pairs on their meshes (at one configuration
        ``"auto"`` is ``"always"``: a pair's distance on its meshes is never below its
        polytopes').

    Returns
    -------
    floor, self : numpy.ndarray, shape (K,)
        m; inf where there is no floor (nor surroundings), or no pair.
    """
    check_choice(meshes, "meshes", "configuration_clearance", MESHES)
    geometry, pairs, floor_z, clear = _setup(robot, floor, clearance, geometry, acm,
                                             "configuration_clearance")  # fmt: skip
    follow = _Follower(robot, geometry, pairs, floor_z, surroundings or (),
                       None if meshes == "never" else _refine(clear))  # fmt: skip
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    out = np.array([follow.at(0.0, x) for x in Q]).reshape(len(Q), 2)
    return out[:, 1], out[:, 0]


def path_clearance(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    *,
    floor: float | str | None = "auto",
    clearance: tuple[float, float] = (FLOOR_CLEARANCE, SELF_CLEARANCE),
    geometry: CollisionGeometry | None = None,
    acm: AllowedCollisions | None = None,
    surroundings: list[Obstacle] | None = None,
    meshes: str = "auto",
) -> Clearance:
    """The least distances along a recorded motion (a run's true state), as
    :func:`check_clearance` follows a reference: ``V`` is the records' own fastest point
    speed, and the next sample is the last record within the step.

    Parameters
    ----------
    robot : Robot
    t : numpy.ndarray, shape (K,)
        s.
    q : numpy.ndarray, shape (K, nq)
        Configurations.
    v : numpy.ndarray, shape (K, nv)
        Velocities.
    floor, clearance, geometry, acm, surroundings, meshes
        As :func:`check_clearance` takes them.
    """
    check_choice(meshes, "meshes", "path_clearance", MESHES)
    if meshes == "auto":
        kw = {"floor": floor, "clearance": clearance, "geometry": geometry, "acm": acm,
              "surroundings": surroundings}  # fmt: skip
        coarse = path_clearance(robot, t, q, v, meshes="never", **kw)
        return coarse if coarse.ok else path_clearance(robot, t, q, v, meshes="always", **kw)
    started = time.perf_counter()
    geometry, pairs, floor_z, clear = _setup(robot, floor, clearance, geometry, acm,
                                              "path_clearance")  # fmt: skip
    t, q, v = np.asarray(t, float), np.asarray(q, float), np.asarray(v, float)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(v).all(axis=1)
    t, q, v = t[ok], q[ok], v[ok]
    R = _reach(robot, geometry)
    fine = meshes == "always" and len(t) > 0
    speeds = _pair_speeds(_pair_paths(robot, geometry, pairs), v, R) if fine else None
    follow = _Follower(robot, geometry, pairs, floor_z, surroundings or (),
                       _refine(clear) if fine else None, clear, speeds)  # fmt: skip
    if not len(t):
        return follow.report(clear, started)
    V = max(float((np.abs(v) @ R).max()), 1e-9)
    k = 0
    while k < len(t):
        d, f = follow.at(float(t[k]), q[k])
        # The next sample is the last record within the step (at least the next record).
        step = _step(d, f, clear, V, follow.h_self)
        last = int(np.searchsorted(t, t[k] + step, side="right")) - 1
        k = max(k + 1, last)
    return follow.report(clear, started)


class NearShapes:
    """Which of the check's shapes is closer than its clearance, one configuration at a time.

    Built once (the geometry, the pairs and the floor, as :func:`check_clearance` takes them);
    each call costs a few bounding-sphere gaps and the exact distances they leave.

    Attributes
    ----------
    geometry : CollisionGeometry
        The shapes (the viewer draws them).
    """

    def __init__(self, robot: Robot, *, floor: float | str | None = "auto",
                 clearance: tuple[float, float] = (FLOOR_CLEARANCE, SELF_CLEARANCE),
                 geometry: CollisionGeometry | None = None,
                 acm: AllowedCollisions | None = None,
                 surroundings: list[Obstacle] | None = None) -> None:  # fmt: skip
        geometry, pairs, floor_z, clear = _setup(robot, floor, clearance, geometry, acm,
                                                 "NearShapes")  # fmt: skip
        self.geometry, self.clearance = geometry, clear
        self._follow = _Follower(robot, geometry, pairs, floor_z, surroundings or (),
                                 _refine(clear))  # fmt: skip
        self._I = np.array([i for i, _ in pairs], dtype=int)
        self._J = np.array([j for _, j in pairs], dtype=int)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """(n,) bool at configuration ``q`` (nq,): shape ``k`` is closer than the self-clearance
        to a checked partner, or than the floor's clearance to the floor or an obstacle."""
        c_floor, c_self = self.clearance
        follow = self._follow
        near = np.zeros(len(self.geometry), dtype=bool)
        follow.dist.update(np.asarray(q, dtype=float))
        if len(self._I):
            close = follow.dist.bounded(c_self) < c_self
            for k in np.flatnonzero(close):  # the polytopes' near pairs, on their meshes
                fine = follow.dist.on_meshes(int(k))
                close[k] = fine is None or fine < c_self
            near[self._I[close]] = True
            near[self._J[close]] = True
        if follow.watched:
            near[np.asarray(follow.watched)[follow.heights() < c_floor]] = True
        if follow.obstacles:
            near[np.asarray(follow.moving)[(follow.cells() < c_floor).any(axis=0)]] = True
        return near

    def placements(self) -> list[pin.SE3]:
        """The shapes' placements at the last call's configuration."""
        return [M.copy() for M in self._follow.dist.gdata.oMg]


def near_shapes(robot: Robot, Q: np.ndarray, **kwargs: Any) -> tuple[np.ndarray, CollisionGeometry]:
    """:class:`NearShapes` over configurations ``Q`` (K, nq): ``(near (K, n) bool, geometry)``;
    ``kwargs`` as :class:`NearShapes` takes them."""
    check = NearShapes(robot, **kwargs)
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    return np.array([check(x) for x in Q]).reshape(len(Q), len(check.geometry)), check.geometry
