"""What an identification found, as an object and as a JSON file, and the arm that carries it.

The file (``rbfnn identify --out FILE``, :meth:`Identification.save`)::

    {
      "format": "rbfnn-identification/1",
      "arm": "ur5",
      "joints": {
        "shoulder_pan_joint": {
          "armature": 0.0201, "viscous": 0.500, "coulomb": 1.00,
          "armature_std": 2e-5, "viscous_std": 4e-4, "coulomb_std": 6e-4,
          "excited": {"armature": true, "viscous": true, "coulomb": true},
          "residual_rms": 0.006,
          "units": {"armature": "kg m^2", "viscous": "N m s/rad", "coulomb": "N m"}
        }, ...
      },
      "links": {"shoulder_link": {"mass": 3.7, "com": [0, 0, 0], "inertia": [[...], ...]}},
      "condition": 3.1,
      "coulomb_eps": 0.01,
      "source": {"kind": "excitation", "arm": "ur5", "duration_s": 60, "profile": "industrial",
                 ...}
    }

``joints`` is keyed by joint name: each joint's armature (its **whole** rotor inertia, not an
addition to one declared elsewhere), viscous and Coulomb friction, in kg m^2, N m s/rad and N
m (kg, N s/m and N on a prismatic joint), with their standard deviations (null where the
parameter was not excited: it then holds its prior) and what the data excited. ``links``,
where the link parameters were identified (``rbfnn identify --links``), is keyed by URDF link
name: the body the joint moves (fixed links merged into it), its ``mass`` (kg), ``com`` (3, m)
and 3 x 3 ``inertia`` about that centre (kg m^2), in the link's frame, as URDF's
``<inertial>`` gives them. ``source`` says where the data came from.

:meth:`Identification.apply` gives a copy of a :class:`rbfnn.Robot` whose model carries the
estimates: ``model.armature`` set to the file's armature, ``model.inertias`` to its links. The
plant of a run keeps its own copy, with the truth.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from .regressor import JOINT_PARAMETERS

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["FORMAT", "Identification", "link_entries", "unit_names"]

#: The ``format`` of the file.
FORMAT = "rbfnn-identification/1"

_UNITS = {
    False: {"armature": "kg m^2", "viscous": "N m s/rad", "coulomb": "N m"},
    True: {"armature": "kg", "viscous": "N s/m", "coulomb": "N"},
}


def unit_names(robot: Robot) -> list[dict[str, str]]:
    """The units of each joint's parameters, (nv,) dicts (prismatic joints in kg, N s/m, N)."""
    return [dict(_UNITS[bool(p)]) for p in robot.prismatic]


@dataclass
class Identification:
    """Estimates of what an arm's URDF lacks, with their uncertainty.

    Attributes
    ----------
    arm : str
        The arm's name.
    joints : list of str, length nv
        The joint of each velocity DOF.
    armature, viscous, coulomb : numpy.ndarray, shape (nv,)
        kg m^2, N m s/rad, N m (kg, N s/m, N on a prismatic joint). The armature is the joint's
        whole rotor inertia.
    armature_std, viscous_std, coulomb_std : numpy.ndarray, shape (nv,)
        Standard deviations, same units; NaN where the parameter was not excited.
    excited : dict of str to numpy.ndarray of bool, shape (nv,)
        Per parameter name (:data:`~rbfnn.identification.regressor.JOINT_PARAMETERS`): whether
        the data determined it (False: it holds its prior).
    residual : numpy.ndarray, shape (nv,)
        RMS of each joint's torque residual over the samples fitted, N m (N).
    condition : float
        Condition number of the fit's regressor, its columns scaled to unit norm.
    links : dict, optional
        Link name to ``{"mass", "com", "inertia"}`` (and their ``_std``), where identified.
    coulomb_eps : float
        The velocity scale of the Coulomb law the friction was fitted with, rad/s.
    source : dict
        Where the data came from (JSON-able).
    """

    arm: str
    joints: list[str]
    armature: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    armature_std: np.ndarray
    viscous_std: np.ndarray
    coulomb_std: np.ndarray
    excited: dict[str, np.ndarray]
    residual: np.ndarray
    condition: float
    links: dict[str, dict[str, Any]] | None = None
    coulomb_eps: float = 1e-2
    source: dict[str, Any] = field(default_factory=dict)
    units: list[dict[str, str]] | None = None

    def value(self, name: str) -> np.ndarray:
        """The estimates of one parameter (``"armature"``, ``"viscous"``, ``"coulomb"``)."""
        return getattr(self, name)

    def std(self, name: str) -> np.ndarray:
        """The standard deviations of one parameter."""
        return getattr(self, f"{name}_std")

    # ------------------------------------------------------------------ the arm
    def check(self, robot: Robot, where: str | None = None) -> None:
        """Raise unless these are estimates of ``robot``'s joints (and links).

        Raises
        ------
        rbfnn.errors.ParameterError
            Names the joints missing and those that are not the arm's.
        """
        where = where or f"The identification of {self.arm}"
        names = robot.velocity_joint_names
        if list(self.joints) != names:
            missing = [j for j in names if j not in self.joints]
            unknown = [j for j in self.joints if j not in names]
            detail = (
                "; ".join(
                    p
                    for p in (
                        f"missing {', '.join(missing)}" if missing else "",
                        f"not joints of the arm: {', '.join(unknown)}" if unknown else "",
                    )
                    if p
                )
                or "in another order"
            )
            raise ParameterError(
                f"{where}: its joints are not those of {robot.name} ({', '.join(names)}): {detail}."
            )
        if self.links:
            frames = _body_frames(robot)
            unknown = [n for n in self.links if n not in frames]
            if unknown:
                raise ParameterError(
                    f"{where}: its links {', '.join(unknown)} are not bodies of {robot.name} "
                    f"(expected links among {', '.join(frames)})."
                )

    def apply(self, robot: Robot) -> Robot:
        """A copy of ``robot`` whose model carries these estimates.

        ``model.armature`` becomes the estimated armature (the joint's whole rotor inertia: it
        replaces what the model had, it is not added to it), and each identified link's body
        its estimated mass, centre of mass and inertia. Friction is not part of a Pinocchio
        model; it stays here. ``robot`` itself is unchanged.

        Raises
        ------
        rbfnn.errors.ParameterError
            Estimates of another arm's joints (:meth:`check`).
        """
        self.check(robot)
        out = robot.copy()
        out.model.armature = np.asarray(self.armature, dtype=float).copy()
        if self.links:
            frames = _body_frames(out)
            for name, entry in self.links.items():
                joint, placement = frames[name]
                inertia = pin.Inertia(
                    float(entry["mass"]),
                    np.asarray(entry["com"], dtype=float),
                    np.asarray(entry["inertia"], dtype=float),
                )
                out.model.inertias[joint] = placement.act(inertia)
        out.data = out.model.createData()
        return out

    def torque(self, robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The torque the arm needs at the states ``q`` (K, nq), ``v``, ``a`` (K, nv) by these
        estimates: RNEA of :meth:`apply` (``robot``), plus the viscous and Coulomb friction
        (the law they were fitted with), N m (N), shape (K, nv)."""
        model = self.apply(robot).model
        data = model.createData()
        out = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
        v = np.asarray(v, dtype=float)
        return out + self.viscous * v + self.coulomb * np.tanh(v / self.coulomb_eps)

    # ------------------------------------------------------------------ the file
    def to_dict(self) -> dict[str, Any]:
        """The file's content (see the module's notes)."""
        units = self.units or [dict(_UNITS[False]) for _ in self.joints]
        joints = {}
        for i, name in enumerate(self.joints):
            entry: dict[str, Any] = {}
            for p in JOINT_PARAMETERS:
                entry[p] = float(self.value(p)[i])
            for p in JOINT_PARAMETERS:
                s = float(self.std(p)[i])
                entry[f"{p}_std"] = s if math.isfinite(s) else None
            entry["excited"] = {p: bool(self.excited[p][i]) for p in JOINT_PARAMETERS}
            entry["residual_rms"] = float(self.residual[i])
            entry["units"] = units[i]
            joints[name] = entry
        doc: dict[str, Any] = {"format": FORMAT, "arm": self.arm, "joints": joints}
        if self.links:
            doc["links"] = _jsonable(self.links)
        doc["condition"] = float(self.condition) if math.isfinite(self.condition) else None
        doc["coulomb_eps"] = float(self.coulomb_eps)
        doc["source"] = _jsonable(self.source)
        return doc

    def save(self, path: str | os.PathLike) -> Path:
        """Write the file atomically (:func:`rbfnn.io.write_json`)."""
        from ..io import write_json

        return write_json(path, self.to_dict())

    @classmethod
    def from_dict(cls, doc: Any, where: str = "identification") -> Identification:
        """Read the content of a file (see :meth:`to_dict`).

        Raises
        ------
        rbfnn.errors.ParameterError
            One line naming ``where`` and what was expected.
        """
        expected = (
            "expected an rbfnn identification file: JSON with a 'joints' object keyed by joint "
            "name, each with numbers armature, viscous and coulomb (rbfnn identify --out)"
        )
        if not isinstance(doc, dict) or not isinstance(doc.get("joints"), dict):
            raise ParameterError(f"{where}: has no 'joints' object; {expected}.")
        fmt = doc.get("format", FORMAT)
        if not (isinstance(fmt, str) and fmt.startswith("rbfnn-identification/")):
            raise ParameterError(f"{where}: its format is {fmt!r}; {expected}.")
        if not doc["joints"]:
            raise ParameterError(f"{where}: its 'joints' object is empty; {expected}.")
        names = list(doc["joints"])
        values: dict[str, list[float]] = {p: [] for p in JOINT_PARAMETERS}
        stds: dict[str, list[float]] = {p: [] for p in JOINT_PARAMETERS}
        excited: dict[str, list[bool]] = {p: [] for p in JOINT_PARAMETERS}
        residual, units = [], []
        for name in names:
            entry = doc["joints"][name]
            if not isinstance(entry, dict):
                raise ParameterError(f"{where}: joint {name!r} is not an object; {expected}.")
            for p in JOINT_PARAMETERS:
                x = entry.get(p)
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    raise ParameterError(
                        f"{where}: joint {name!r} has {p} = {x!r}; expected a finite number >= 0."
                    )
                if x < 0:
                    raise ParameterError(
                        f"{where}: joint {name!r} has {p} = {x!r}; expected a number >= 0 (a "
                        "physical armature and friction are not negative)."
                    )
                values[p].append(float(x))
                s = entry.get(f"{p}_std")
                stds[p].append(float(s) if isinstance(s, (int, float)) else math.nan)
                flags = entry.get("excited") or {}
                excited[p].append(bool(flags.get(p, True)))
            r = entry.get("residual_rms")
            residual.append(float(r) if isinstance(r, (int, float)) else math.nan)
            units.append(entry.get("units") or dict(_UNITS[False]))
        links = doc.get("links")
        if links is not None:
            links = _read_links(links, where)
        cond = doc.get("condition")
        return cls(
            arm=str(doc.get("arm", "")),
            joints=names,
            armature=np.array(values["armature"]),
            viscous=np.array(values["viscous"]),
            coulomb=np.array(values["coulomb"]),
            armature_std=np.array(stds["armature"]),
            viscous_std=np.array(stds["viscous"]),
            coulomb_std=np.array(stds["coulomb"]),
            excited={p: np.array(v, dtype=bool) for p, v in excited.items()},
            residual=np.array(residual),
            condition=float(cond) if isinstance(cond, (int, float)) else math.nan,
            links=links,
            coulomb_eps=float(doc.get("coulomb_eps", 1e-2)),
            source=dict(doc.get("source") or {}),
            units=units,
        )

    @classmethod
    def load(cls, path: str | os.PathLike, robot: Robot | None = None) -> Identification:
        """Read a file written by :meth:`save`; with ``robot``, check it is that arm's.

        Raises
        ------
        rbfnn.errors.ParameterError
            No such file, not JSON, not an identification (naming what was expected), or
            joints that are not ``robot``'s.
        """
        p = Path(path)
        if not p.is_file():
            raise ParameterError(f"{p}: no such file (an identification, rbfnn identify --out).")
        try:
            doc = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ParameterError(
                f"{p}: is not JSON ({' '.join(str(exc).split())}); expected an rbfnn "
                "identification file (rbfnn identify --out)."
            ) from None
        out = cls.from_dict(doc, str(p))
        if robot is not None:
            out.check(robot, str(p))
        return out

    # ------------------------------------------------------------------ printing
    def table(self) -> list[str]:
        """Lines of a per-joint table: each estimate with its standard deviation, and which
        the data did not excite (then the prior held)."""
        w = max(12, *(len(j) for j in self.joints))
        units = self.units or [dict(_UNITS[False]) for _ in self.joints]
        u0 = units[0]
        mixed = any(u != u0 for u in units)
        head = [f"{p} ({u0[p]})" if not mixed else p for p in JOINT_PARAMETERS]
        lines = [f"  {'joint':<{w}}  " + "  ".join(f"{h:>24}" for h in head)
                 + f"  {'residual':>9}"]  # fmt: skip
        for i, j in enumerate(self.joints):
            cells = []
            for p in JOINT_PARAMETERS:
                x, s = self.value(p)[i], self.std(p)[i]
                if not self.excited[p][i]:
                    cells.append(f"{x:.4g} (not excited)")
                else:
                    cells.append(f"{x:.4g} +- {s:.2g}")
            lines.append(f"  {j:<{w}}  " + "  ".join(f"{c:>24}" for c in cells)
                         + f"  {self.residual[i]:>9.3g}")  # fmt: skip
        return lines


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _body_frames(robot: Robot) -> dict[str, tuple[int, pin.SE3]]:
    """Each moving body's link, by name: its joint and the link frame's placement in the
    joint frame (the first BODY frame of each joint: the joint's child link)."""
    out: dict[str, tuple[int, pin.SE3]] = {}
    seen: set[int] = set()
    for f in robot.model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint > 0 and f.parentJoint not in seen:
            seen.add(f.parentJoint)
            out[f.name] = (int(f.parentJoint), pin.SE3(f.placement))
    return out


def link_entries(robot: Robot, inertias: list[pin.Inertia]) -> dict[str, dict[str, Any]]:
    """The ``links`` of a file: body ``i``'s inertia (in its joint's frame) as its link's mass,
    centre of mass and inertia about it, in the link's frame.

    Parameters
    ----------
    robot : Robot
    inertias : list of pinocchio.Inertia, length njoints - 1
        Body by body, in the joint frames (as ``model.inertias[1:]``).
    """
    out = {}
    for name, (joint, placement) in _body_frames(robot).items():
        local = placement.actInv(inertias[joint - 1])
        out[name] = {
            "mass": float(local.mass),
            "com": np.asarray(local.lever, dtype=float).tolist(),
            "inertia": np.asarray(local.inertia, dtype=float).tolist(),
        }
    return out


def _read_links(links: Any, where: str) -> dict[str, dict[str, Any]]:
    expected = "expected a 'links' object keyed by link name, each with mass, com (3) and a 3x3 "
    if not isinstance(links, dict):
        raise ParameterError(f"{where}: {expected}inertia.")
    out = {}
    for name, entry in links.items():
        try:
            m = float(entry["mass"])
            c = np.asarray(entry["com"], dtype=float)
            inertia = np.asarray(entry["inertia"], dtype=float)
        except (TypeError, KeyError, ValueError):
            raise ParameterError(f"{where}: link {name!r}: {expected}inertia.") from None
        if not (math.isfinite(m) and m > 0) or c.shape != (3,) or inertia.shape != (3, 3):
            raise ParameterError(
                f"{where}: link {name!r}: {expected}inertia (a positive mass). Got mass {m}, "
                f"com of shape {c.shape}, inertia of shape {inertia.shape}."
            )
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(inertia))):
            raise ParameterError(f"{where}: link {name!r}: its com and inertia must be finite.")
        out[str(name)] = {**entry, "mass": m, "com": c.tolist(), "inertia": inertia.tolist()}
    return out
