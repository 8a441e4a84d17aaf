"""Which pairs of links a clearance check leaves out: an allowed-collision matrix.

Generated the way MoveIt's setup assistant generates an SRDF's ``<disable_collisions>``:

- **adjacent**: links that a URDF joint connects (their geometry touches by design);
- **default**: in contact (distance at most 0) at the arm's neutral configuration;
- **always**: within the self-clearance in at least :data:`ALWAYS` of the random
  configurations: a pair the arm's own structure keeps that close (MoveIt's rule, in contact,
  is this rule at a clearance of zero). No reference could keep such a pair clear;
- **never**: never within the self-clearance in any of :data:`SAMPLES` random configurations
  within the joint limits (seeded): a pair that the arm's own joints cannot bring close.

Links on one rigid body (fixed joints between them) keep one distance whatever the joints do,
and are never checked. Everything else is checked, bodies that do not move with the arm's
joints among them: a base, a torso, another arm or locked fingers are obstacles to the moving
links (their pair is left out only by the rules above, as any pair is). A user's SRDF, where
given, replaces the generated matrix: its ``<disable_collisions link1= link2=>`` are the pairs
left out.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError

if TYPE_CHECKING:
    from .collision import CollisionGeometry
    from .robot import Robot

__all__ = ["ALWAYS", "SAMPLES", "AllowedCollisions", "PairDistances", "generate_acm", "read_srdf"]

#: Random configurations of the "never" and "always" rules (MoveIt's default density).
SAMPLES = 10000
#: A pair within the self-clearance in at least this share of them is always that close.
ALWAYS = 0.95


def _key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


@dataclass
class AllowedCollisions:
    """Link pairs a check leaves out, each with its reason.

    Attributes
    ----------
    reasons : dict of (str, str) to str
        ``(link, link)`` (sorted) to ``"adjacent"``, ``"default"``, ``"always"``, ``"never"``
        or ``"srdf"``.
    source : str
        ``"generated"`` or the SRDF's path.
    """

    reasons: dict[tuple[str, str], str] = field(default_factory=dict)
    source: str = "generated"

    def allows(self, a: str, b: str) -> bool:
        """Whether the pair of links ``a``, ``b`` is left out of the check."""
        return _key(a, b) in self.reasons

    def count(self, reason: str) -> int:
        return sum(1 for r in self.reasons.values() if r == reason)


def candidate_pairs(geometry: CollisionGeometry) -> list[tuple[int, int]]:
    """Object pairs on different rigid bodies (Pinocchio joints), before any matrix."""
    objs = geometry.model.geometryObjects
    n = len(objs)
    return [(i, j) for i in range(n) for j in range(i + 1, n)
            if objs[i].parentJoint != objs[j].parentJoint
            and geometry.links[i] != geometry.links[j]]  # fmt: skip


def link_distances(robot: Robot, geometry: CollisionGeometry, pairs: list[tuple[int, int]],
                   q: np.ndarray, gdata: pin.GeometryData | None = None) -> np.ndarray:  # fmt: skip
    """The distance of each object pair at configuration ``q``, m (negative: penetration)."""
    gm = geometry.model
    if gdata is None:
        gm.removeAllCollisionPairs()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gdata = pin.GeometryData(gm)
    pin.computeDistances(robot.model, robot.data, gm, gdata, q)
    return np.array([r.min_distance for r in gdata.distanceResults])


class PairDistances:
    """Distances of many object pairs, exact only where their bounding spheres say it matters.

    Each object's sphere is centred on its frame's origin with its radius about it
    (:attr:`~.collision.CollisionGeometry.radius`), so the gap between two spheres is a lower
    bound of the objects' distance. :meth:`least` finds the least distance exactly by
    computing pairs in the order of their gaps until the next gap exceeds the least found;
    :meth:`bounded` is exact where the gap is within a threshold and the gap elsewhere.

    **On the meshes, where the outer polytopes are too coarse.** An outer polytope fills a
    mesh's concavities: a clevis or a link that wraps around its neighbour comes closer to it
    as polytopes than as meshes (PR2's forearm and upper arm overlap by 5 cm as polytopes
    where their meshes keep 1 cm). With ``refine``, :meth:`least` measures a pair whose
    polytopes are within ``refine`` on the URDF's own collision meshes instead (coal's BVH
    distance), where one of the two comes from a mesh (the other keeps its own shape). The
    polytopes contain the meshes,
    so the polytope distance stays a lower bound of the mesh distance and the search's order
    holds. The meshes load on the first such pair: an arm whose polytopes keep clear never
    loads them.
    """

    def __init__(self, robot: Robot, geometry: CollisionGeometry, pairs: list[tuple[int, int]]):
        self.robot, self.geometry = robot, geometry
        gm = geometry.model
        gm.removeAllCollisionPairs()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.gdata = pin.GeometryData(gm)
        self.data = robot.model.createData()
        p = np.asarray(pairs, dtype=int).reshape(-1, 2)
        self.I, self.J = p[:, 0], p[:, 1]
        self.r = np.asarray(geometry.radius, dtype=float)[self.I] + np.asarray(
            geometry.radius, dtype=float)[self.J]  # fmt: skip
        self._meshes: list | None = None  # by object: the URDF's mesh, or None
        self._known = {}
        #: Pairs measured on the meshes (:meth:`least` with ``refine``).
        self.refined = 0

    def update(self, q: np.ndarray) -> None:
        """Place the objects at configuration ``q``."""
        self._known: dict[int, float] = {}  # the distances measured at this configuration
        model, gm = self.robot.model, self.geometry.model
        pin.forwardKinematics(model, self.data, q)
        pin.updateGeometryPlacements(model, self.data, gm, self.gdata)

    def gaps(self) -> np.ndarray:
        """Each pair's bounding-sphere gap at the last :meth:`update`, m."""
        C = np.array([M.translation for M in self.gdata.oMg])
        return np.linalg.norm(C[self.I] - C[self.J], axis=1) - self.r

    def exact(self, k: int) -> float:
        return float(pin.computeDistance(self.geometry.model, self.gdata, int(k)).min_distance)

    def meshes(self) -> list:
        """Each object's own collision mesh (a ``coal.BVHModelBase``), or None where the object
        is no simplified mesh (a primitive, which coal measures exactly, or a stand-in) or
        the meshes do not load."""
        if self._meshes is None:
            import coal

            gm = self.geometry.model
            self._meshes = [None] * gm.ngeoms
            try:
                src = self.robot.geometry("collision")
            except Exception:  # meshes that do not load: the polytopes stay the check
                return self._meshes
            by_name = {o.name: o for o in src.geometryObjects}
            for k, obj in enumerate(gm.geometryObjects):
                mine = by_name.get(obj.name)
                if (
                    mine is not None
                    and isinstance(mine.geometry, coal.BVHModelBase)
                    and isinstance(obj.geometry, coal.ConvexBase)
                ):
                    self._meshes[k] = mine.geometry
        return self._meshes

    def on_meshes(self, k: int) -> float | None:
        """Pair ``k``'s distance on the URDF's meshes at the last :meth:`update`, m (None where
        neither of its objects has a mesh)."""
        import coal

        meshes = self.meshes()
        i, j = int(self.I[k]), int(self.J[k])
        if meshes[i] is None and meshes[j] is None:
            return None
        # The side without a mesh keeps its own shape: a primitive is exact, a stand-in's
        # polytope still bounds its link from outside.
        objs = self.geometry.model.geometryObjects
        a = objs[i].geometry if meshes[i] is None else meshes[i]
        b = objs[j].geometry if meshes[j] is None else meshes[j]
        Mi, Mj = self.gdata.oMg[i], self.gdata.oMg[j]
        Ti = coal.Transform3s(Mi.rotation, Mi.translation)
        Tj = coal.Transform3s(Mj.rotation, Mj.translation)
        self.refined += 1
        return float(coal.distance(a, Ti, b, Tj, coal.DistanceRequest(), coal.DistanceResult()))

    def time_to(self, clearance: float, speed: np.ndarray, refine: float | None = None,
                floor: float = 0.0) -> float:  # fmt: skip
        """A lower bound of the time, s, before any pair comes closer than ``clearance``, m, by
        ``max(d - clearance, floor)`` at most: ``min_p max(d_p - clearance, floor) / speed_p``
        at the last :meth:`update`, with ``speed`` (npairs,) each pair's bound of how fast its
        distance can change, m/s. Pairs are measured in the order of their gaps' bound and
        only while that bound is below the least found (the gap is a lower bound of the
        distance); ``refine`` as :meth:`least` takes it."""
        if not len(self.I):
            return np.inf
        g = self.gaps()
        speed = np.asarray(speed, dtype=float)
        lower = np.maximum(g - clearance, floor) / speed
        known = self._known
        best = np.inf
        for k in np.argsort(lower):
            if lower[k] >= best:
                break
            d = known.get(int(k))
            if d is None:
                d = self._distance(int(k), refine)
            best = min(best, max(d - clearance, floor) / speed[k])
        return best

    def _distance(self, k: int, refine: float | None) -> float:
        """Pair ``k``'s distance: on the polytopes, and on the meshes where the polytopes are
        within ``refine``."""
        d = self.exact(k)
        if refine is not None and d < refine:
            fine = self.on_meshes(k)
            d = d if fine is None else max(d, fine)
        self._known[k] = d
        return d

    def least(self, refine: float | None = None) -> tuple[float, int]:
        """The least distance over the pairs and its pair's index (inf, -1 with no pair).

        Parameters
        ----------
        refine : float, optional
            Measure a pair whose polytopes are within this distance, m, on its meshes (the
            class notes). None: the polytopes only.
        """
        if not len(self.I):
            return np.inf, -1
        g = self.gaps()
        best, at = np.inf, -1
        for k in np.argsort(g):
            if g[k] >= best:
                break
            d = self._distance(int(k), refine)
            if d < best:
                best, at = d, int(k)
        return best, at

    def bounded(self, threshold: float) -> np.ndarray:
        """Each pair's distance where its gap is at most ``threshold``, its gap elsewhere."""
        g = self.gaps()
        for k in np.flatnonzero(g <= threshold):
            g[k] = self.exact(k)
        return g


def generate_acm(
    robot: Robot,
    geometry: CollisionGeometry,
    *,
    clearance: float = 0.005,
    samples: int = SAMPLES,
    seed: int = 0,
) -> AllowedCollisions:
    """The allowed-collision matrix of the module's notes.

    Parameters
    ----------
    robot : Robot
    geometry : CollisionGeometry
        :func:`~.collision.collision_geometry` of ``robot``.
    clearance : float
        The self-clearance of the "always" and "never" rules, m.
    samples : int
        Random configurations.
    seed : int

    Returns
    -------
    AllowedCollisions
    """
    if samples < 1:
        raise ParameterError(
            f"The 'samples' parameter of generate_acm must be >= 1. Got {samples}."
        )
    links = geometry.links
    pairs = candidate_pairs(geometry)
    reasons: dict[tuple[str, str], str] = {}
    adjacent = _adjacent_links(robot)
    for i, j in pairs:
        k = _key(links[i], links[j])
        if k in adjacent:
            reasons[k] = "adjacent"
    left = [(i, j) for i, j in pairs if _key(links[i], links[j]) not in reasons]
    if not left:
        return AllowedCollisions(reasons)
    keys = sorted({_key(links[i], links[j]) for i, j in left})
    index = {k: n for n, k in enumerate(keys)}
    col = np.array([index[_key(links[i], links[j])] for i, j in left])

    def by_link(d: np.ndarray) -> np.ndarray:
        out = np.full(len(keys), np.inf)
        np.minimum.at(out, col, d)
        return out

    dist = PairDistances(robot, geometry, left)
    dist.update(pin.neutral(robot.model))
    d0 = by_link(dist.bounded(0.0))
    rng = np.random.default_rng(seed)
    closest = np.full(len(keys), np.inf)
    near = np.zeros(len(keys))
    for _ in range(samples):
        dist.update(robot.random_configuration(rng))
        d = by_link(dist.bounded(clearance))
        np.minimum(closest, d, out=closest)
        near += d <= clearance
    for n, k in enumerate(keys):
        if d0[n] <= 0:
            reasons[k] = "default"
        elif near[n] >= ALWAYS * samples:
            reasons[k] = "always"
        elif closest[n] > clearance:
            reasons[k] = "never"
    return AllowedCollisions(reasons)


def _adjacent_links(robot: Robot) -> set[tuple[str, str]]:
    """Link pairs a URDF joint connects."""
    from lxml import etree

    if not robot.xml:
        return set()
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    root = etree.fromstring(robot.xml.encode(), parser=parser)
    out = set()
    for joint in root.iter("joint"):
        p, c = joint.find("parent"), joint.find("child")
        if p is not None and c is not None:
            out.add(_key(p.get("link", ""), c.get("link", "")))
    return out


def read_srdf(path: str | Path, robot: Robot) -> AllowedCollisions:
    """The ``<disable_collisions>`` of an SRDF (MoveIt's format) as the matrix.

    Raises
    ------
    rbfnn.errors.ParameterError
        A missing or malformed file, or a pair naming a link the arm does not have.
    """
    from lxml import etree

    path = Path(path)
    try:
        root = etree.parse(str(path), etree.XMLParser(resolve_entities=False, no_network=True,
                                                      load_dtd=False)).getroot()  # fmt: skip
    except (OSError, etree.XMLSyntaxError) as exc:
        raise ParameterError(
            f"{path}: cannot read the SRDF ({exc}); expected MoveIt's SRDF XML."
        ) from None
    known = {f.name for f in robot.model.frames if f.type == pin.FrameType.BODY}
    reasons = {}
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        for name in (a, b):
            if name not in known:
                raise ParameterError(
                    f"{path}: <disable_collisions> names the link {name!r}, which {robot.name} "
                    "does not have; expected the links of the arm's URDF."
                )
        reasons[_key(a, b)] = "srdf"
    return AllowedCollisions(reasons, str(path))
