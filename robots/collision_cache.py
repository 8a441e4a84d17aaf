"""An arm's check geometry and allowed-collision matrix, built once and kept on disk.

Building them costs seconds (SO-101's meshes take 2.5 s to load and its matrix 6 s of random
configurations), and they depend only on the URDF's text, its locked joints and the settings.
:func:`clearance_model` keeps them as JSON in the user's cache folder (``$RBFNN_CACHE_DIR``,
else ``$XDG_CACHE_HOME/rbfnn``, else ``~/.cache/rbfnn``), keyed by a hash of all of these,
written atomically. A file that cannot be read is rebuilt; a folder that cannot be written only
costs the time.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin

from .acm import SAMPLES, AllowedCollisions, generate_acm
from .collision import DIRECTIONS, CollisionGeometry, collision_geometry

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["cache_dir", "clearance_model"]

#: Bumped when what is stored, or how it is built, changes.
FORMAT = 2


def cache_dir() -> Path:
    """The cache folder (see the module's notes)."""
    env = os.environ.get("RBFNN_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rbfnn"


def _key(robot: Robot, clearance: float, samples: int, srdf: str | None) -> str:
    h = hashlib.sha256()
    h.update(f"{FORMAT}|{DIRECTIONS}|{samples}|{clearance!r}|{robot.locked!r}".encode())
    h.update((robot.xml or robot.name).encode())
    h.update((srdf or "").encode())
    return h.hexdigest()[:32]


def _shape_doc(geo: coal.CollisionGeometry) -> dict[str, Any] | None:
    if isinstance(geo, coal.ConvexBase):
        return {"type": "convex", "points": np.asarray(geo.points()).tolist()}
    if isinstance(geo, coal.Box):
        return {"type": "box", "size": (2.0 * np.asarray(geo.halfSide)).tolist()}
    if isinstance(geo, coal.Sphere):
        return {"type": "sphere", "radius": geo.radius}
    for cls, name in ((coal.Cylinder, "cylinder"), (coal.Capsule, "capsule"), (coal.Cone, "cone")):
        if isinstance(geo, cls):
            return {"type": name, "radius": geo.radius, "length": 2.0 * geo.halfLength}
    if isinstance(geo, coal.Ellipsoid):
        return {"type": "ellipsoid", "radii": np.asarray(geo.radii).tolist()}
    return None


def _shape(doc: dict[str, Any]) -> coal.CollisionGeometry:
    from .collision import convex_shape

    kind = doc["type"]
    if kind == "convex":
        return convex_shape(np.asarray(doc["points"], dtype=float))
    if kind == "box":
        return coal.Box(*doc["size"])
    if kind == "sphere":
        return coal.Sphere(doc["radius"])
    if kind == "ellipsoid":
        return coal.Ellipsoid(*doc["radii"])
    cls = {"cylinder": coal.Cylinder, "capsule": coal.Capsule, "cone": coal.Cone}[kind]
    return cls(doc["radius"], doc["length"])


def _save(path: Path, geom: CollisionGeometry, acm: AllowedCollisions) -> None:
    from rbfnn.io import write_json

    objs = []
    for o, link, r in zip(geom.model.geometryObjects, geom.links, geom.radius, strict=True):
        shape = _shape_doc(o.geometry)
        if shape is None:
            return  # a shape this file cannot hold: not cached
        objs.append({"name": o.name, "joint": int(o.parentJoint), "frame": int(o.parentFrame),
                     "placement": np.asarray(o.placement.homogeneous).tolist(), "link": link,
                     "radius": float(r), "shape": shape})  # fmt: skip
    pairs = [[a, b, why] for (a, b), why in sorted(acm.reasons.items())]
    doc = {"format": FORMAT, "objects": objs, "stand_ins": geom.stand_ins, "gap": geom.gap,
           "acm": {"source": acm.source, "pairs": pairs}}  # fmt: skip
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, doc)
    except OSError:
        pass  # a read-only cache only costs the time


def _load(path: Path) -> tuple[CollisionGeometry, AllowedCollisions] | None:
    try:
        doc = json.loads(path.read_text())
        if doc.get("format") != FORMAT:
            return None
        model = pin.GeometryModel()
        links, radius = [], []
        for o in doc["objects"]:
            M = pin.SE3(np.asarray(o["placement"], dtype=float))
            model.addGeometryObject(pin.GeometryObject(o["name"], o["joint"], o["frame"], M,
                                                       _shape(o["shape"])))  # fmt: skip
            links.append(o["link"])
            radius.append(o["radius"])
        geom = CollisionGeometry(model, links, np.array(radius), dict(doc["stand_ins"]),
                                 float(doc["gap"]))  # fmt: skip
        reasons = {(a, b): why for a, b, why in doc["acm"]["pairs"]}
        return geom, AllowedCollisions(reasons, doc["acm"]["source"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def clearance_model(
    robot: Robot, *, clearance: float = 0.005, srdf: str | os.PathLike | None = None,
    samples: int = SAMPLES,
) -> tuple[CollisionGeometry, AllowedCollisions]:  # fmt: skip
    """The arm's check geometry and its allowed-collision matrix, from the cache or built.

    Parameters
    ----------
    robot : Robot
    clearance : float
        The self-clearance of the matrix's "never" rule, m.
    srdf : path, optional
        A user's SRDF: its ``<disable_collisions>`` replace the generated matrix.
    samples : int
        Random configurations of the generated matrix.

    Returns
    -------
    (CollisionGeometry, AllowedCollisions)
    """
    from .acm import read_srdf

    srdf_text = Path(srdf).read_text() if srdf is not None and Path(srdf).is_file() else None
    path = cache_dir() / "collision" / f"{_key(robot, clearance, samples, srdf_text)}.json"
    if path.is_file():
        got = _load(path)
        if got is not None and got[0].model.ngeoms:
            if got[0].stand_ins:
                from .collision import stand_in_message

                warnings.warn(stand_in_message(robot.name, got[0].stand_ins), stacklevel=2)
            return got
    geom = collision_geometry(robot)
    if srdf is not None:
        acm = read_srdf(srdf, robot)
    else:
        acm = generate_acm(robot, geom, clearance=clearance, samples=samples)
    _save(path, geom, acm)
    return geom, acm
