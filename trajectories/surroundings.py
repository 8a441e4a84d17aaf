"""A user's cell: boxes and spheres around the arm, from a small TOML or JSON file.

The file lists obstacles in the arm's base frame (m, rad)::

    [[box]]
    name = "table"
    size = [1.2, 0.8, 0.04]        # full edge lengths
    center = [0.4, 0.0, -0.02]
    rpy = [0.0, 0.0, 0.0]          # optional

    [[sphere]]
    name = "lamp"
    radius = 0.1
    center = [0.3, 0.5, 0.6]

(JSON: ``{"box": [...], "sphere": [...]}`` with the same keys.) The clearance check keeps the
arm's moving links at the floor's clearance from each (:mod:`.clearance`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError

__all__ = ["Obstacle", "load_surroundings"]


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: its name, its coal shape and its placement in the base frame."""

    name: str
    shape: coal.CollisionGeometry
    placement: pin.SE3

    def to_dict(self) -> dict[str, Any]:
        M = self.placement
        rpy = pin.rpy.matrixToRpy(M.rotation).tolist()
        if isinstance(self.shape, coal.Box):
            return {"kind": "box", "name": self.name, "size": (2 * self.shape.halfSide).tolist(),
                    "center": M.translation.tolist(), "rpy": rpy}  # fmt: skip
        return {"kind": "sphere", "name": self.name, "radius": self.shape.radius,
                "center": M.translation.tolist()}  # fmt: skip


def _vector(entry: dict, key: str, n: int, where: str, default=None) -> np.ndarray:
    value = entry.get(key, default)
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ParameterError(f"{where}: '{key}' must be {n} finite numbers. Got {value!r} instead.")
    return v


def load_surroundings(path: str | Path) -> list[Obstacle]:
    """The obstacles of a TOML or JSON file (module notes).

    Raises
    ------
    rbfnn.errors.ParameterError
        A missing or malformed file, an unknown kind, or a size, radius or centre that is not
        a finite positive number where one is needed.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(
            f"{path}: cannot read the surroundings file ({exc.strerror})."
        ) from None
    try:
        if path.suffix.lower() == ".json":
            doc = json.loads(text)
        else:
            import tomllib

            doc = tomllib.loads(text)
    except (ValueError, json.JSONDecodeError) as exc:
        kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
        raise ParameterError(
            f"{path}: not valid {kind} ({exc}); expected [[box]] and [[sphere]] tables."
        ) from None
    if not isinstance(doc, dict) or set(doc) - {"box", "sphere"}:
        extra = sorted(set(doc) - {"box", "sphere"}) if isinstance(doc, dict) else doc
        raise ParameterError(f"{path}: expected only 'box' and 'sphere' lists. Got {extra!r}.")
    out = []
    for kind in ("box", "sphere"):
        for n, entry in enumerate(doc.get(kind, [])):
            where = f"{path}: {kind} {n + 1}"
            if not isinstance(entry, dict):
                raise ParameterError(f"{where} must be a table of keys. Got {entry!r}.")
            name = str(entry.get("name", f"{kind}{n + 1}"))
            centre = _vector(entry, "center", 3, where)
            if kind == "box":
                size = _vector(entry, "size", 3, where)
                if not np.all(size > 0):
                    raise ParameterError(f"{where}: 'size' must be positive. Got {size.tolist()}.")
                rpy = _vector(entry, "rpy", 3, where, default=[0.0, 0.0, 0.0])
                shape = coal.Box(*size)
                R = pin.rpy.rpyToMatrix(*rpy)
            else:
                r = entry.get("radius")
                if not isinstance(r, (int, float)) or not (math.isfinite(r) and r > 0):
                    raise ParameterError(f"{where}: 'radius' must be a positive number. Got {r!r}.")
                shape, R = coal.Sphere(float(r)), np.eye(3)
            out.append(Obstacle(name, shape, pin.SE3(R, centre)))
    return out
