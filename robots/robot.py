"""A fixed-base robot arm: a Pinocchio model with its data, names and limits.

Dynamics are thin calls to Pinocchio's free functions (``pin.aba``, ``pin.rnea``, ``pin.crba``);
configuration arithmetic is ``pin.integrate`` / ``pin.difference``, so that joints whose
configuration is not a plain angle (continuous joints: ``nq = 2`` per joint) are handled on their
manifold.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError, URDFError

from .inertia import POLICIES, check_bodies
from .mimic import follow_leaders, mimics
from .urdf_check import read_urdf

__all__ = ["Robot"]

# Pinocchio joint models rbfnn cannot control as an arm joint (it controls fixed-base arms).
_BASE_JOINTS = ("FreeFlyer", "Planar", "Spherical", "Translation")


class Robot:
    """A fixed-base arm wrapping a ``pin.Model`` and its ``pin.Data``.

    Build one with :meth:`from_urdf` (or :func:`rbfnn.robots.load`). Position-like arrays have
    ``nq`` entries, velocity-like ones ``nv``; ``nq > nv`` when the arm has continuous joints.

    Parameters
    ----------
    model : pinocchio.Model
        The kinematic/dynamic model (already reduced, if joints were locked).
    name : str
        A short name, for messages and results.
    urdf_path : pathlib.Path, optional
        The file the model came from, for the viewer's meshes.
    package_dirs : sequence of pathlib.Path, optional
        Where ``package://`` references resolve.
    locked : dict of str to float, optional
        Joints locked at build time and their values (rad or m), to rebuild geometry.

    Attributes
    ----------
    model, data : pinocchio.Model, pinocchio.Data
    nq, nv : int
    joint_names : list of str, length n_joints
        Names of the actuated joints, in model order.
    lower, upper : numpy.ndarray, shape (nq,)
        Position limits (rad or m) as Pinocchio holds them (about +-1.8e308 where the URDF has
        none). :meth:`angle_limits` gives the limits rbfnn uses, per velocity DOF: ``-inf``/
        ``inf`` for none and for placeholder ranges (lower == upper).
    velocity_limit, effort_limit : numpy.ndarray, shape (nv,)
        Velocity (rad/s, m/s) and effort (N m, N) limits; ``inf`` where the URDF gives 0 or
        none. :meth:`units` says which unit each joint uses.
    """

    def __init__(
        self,
        model: pin.Model,
        name: str = "robot",
        urdf_path: Path | None = None,
        package_dirs: Sequence[Path] = (),
        locked: dict[str, float] | None = None,
        xml: str | None = None,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.name = name
        self.urdf_path = urdf_path
        self.package_dirs = [Path(p) for p in package_dirs]
        self.locked = dict(locked or {})
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.joint_names = [model.names[j] for j in range(1, model.njoints)]
        self.xml = xml
        #: Frame a payload is attached to by default (see rbfnn.robots.with_payload); None:
        #: the frame farthest out on the last joint.
        self.tool_frame: str | None = None
        #: Why the arm has no floor by default (a hanging demonstrator, a generated chain, an
        #: arm whose reference a paper fixes); None: it has one, the plane its base stands on
        #: (:func:`rbfnn.trajectories.clearance.default_floor`).
        self.no_floor: str | None = None
        self._geometry: dict[str, pin.GeometryModel] = {}

    # ----------------------------------------------------------------------------- loading
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        *,
        lock_joints: Sequence[str] | dict[str, float] | None = None,
        package_dirs: Sequence[str | os.PathLike] | None = None,
        name: str | None = None,
        inertia: str = "repair",
    ) -> Robot:
        """Load a fixed-base arm from a URDF file.

        Parameters
        ----------
        path : str or os.PathLike
            The URDF file.
        lock_joints : sequence of str or dict of str to float, optional
            Joints to remove from the model, held at 0 (sequence) or at the given value (dict;
            rad or m), e.g. gripper fingers. The links of a locked joint are merged into the
            body they hang from. A mimic joint (``<mimic joint="leader" multiplier="k"
            offset="c">``) follows its leader: locking the leader locks it too, at ``k *
            leader + c``, and so does locking it by name; a value given for it in a dict wins.
        package_dirs : sequence of path, optional
            Folders searched for ``package://`` mesh references. The URDF's own folder and its
            ancestors are always searched too.
        name : str, optional
            Defaults to the file's stem.
        inertia : {"repair", "strict"}
            What to do with a body whose rotational inertia is slightly outside the physically
            consistent ones (principal moments >= 0 satisfying the triangle inequality), as
            rounding in a CAD export leaves a thin part's tensor: "repair" (default) uses the
            nearest consistent tensor in Frobenius norm, mass and centre of mass kept, with one
            warning naming the link and the relative change; "strict" refuses the file. A
            flaw counts as rounding up to ``0.05 sqrt(3)`` (8.7 %) of the body's largest
            principal moment, the most that rounding every entry to two significant digits
            can cause (:data:`rbfnn.robots.inertia.ROUNDING` derives it). Farther, a negative
            moment is an error either way, and a broken triangle inequality of a positive
            semi-definite tensor a warning ("repair", the tensor used as written) or an error
            ("strict"). Bodies are judged after fixed and locked joints are merged.

        Returns
        -------
        Robot

        Raises
        ------
        rbfnn.errors.URDFError
            Missing or malformed file, floating or planar base, unknown locked joint, an
            inertia tensor far from a physical one (or, with ``inertia="strict"``, any
            non-physical one), or an inertia that leaves the joint-space inertia matrix
            singular.
        rbfnn.errors.ParameterError
            ``inertia`` is not "repair" or "strict".

        Warns
        -----
        UserWarning
            A repaired inertia (one per body); a mimic joint whose leader moves (Pinocchio's
            forward dynamics cannot simulate mimic joints, so it moves on its own: the warning
            names the leaders to lock); suspicious limits; missing meshes.
        """
        if inertia not in POLICIES:
            raise ParameterError(
                "The 'inertia' parameter of Robot.from_urdf must be 'repair' or 'strict'. Got "
                f"{inertia!r} instead."
            )
        # One list for the mesh check and the robot: checked.path is this path resolved, and
        # the search path starts from the resolved folder either way.
        search = _package_search_path(Path(path), package_dirs)
        checked = read_urdf(path, search)
        p = Path(path).expanduser()  # messages name the file as the user gave it
        with _native_stderr() as said:
            try:
                model = pin.buildModelFromXML(checked.xml)
            except Exception as exc:  # urdfdom raises std::invalid_argument/runtime_error
                model, failure = None, exc
        if model is None:
            detail = f" ({'; '.join(said)})" if said else ""
            raise URDFError(
                p, f"was rejected by Pinocchio's URDF parser: {failure}{detail}"
            ) from None
        for line in said:
            warnings.warn(f"{p}: urdfdom: {line}", stacklevel=2)
        _check_fixed_base(p, model)
        locked = _normalise_locks(p, model, lock_joints)
        moving = [model.names[j] for j in range(1, model.njoints)]
        by_name = set() if isinstance(lock_joints, dict) else set(locked)
        locked = follow_leaders(p, mimics(checked.xml), moving, locked, by_name)
        if locked:
            ids, q_ref = _lock_reference(p, model, locked)
            try:
                model = pin.buildReducedModel(model, ids, q_ref)
            except (RuntimeError, ValueError) as exc:  # e.g. a joint named like a link
                raise URDFError(
                    p, f"Pinocchio could not lock joints {sorted(locked)}: {exc}", "lock_joints"
                ) from None
        if model.nv == 0:
            raise URDFError(p, "has no movable joint; expected an arm with at least one joint.")
        check_bodies(p, model, inertia, _inertial_links(checked.xml))
        robot = cls(
            model,
            name=name or p.stem,
            urdf_path=checked.path,
            package_dirs=search,
            locked=locked,
            xml=checked.xml,
        )
        robot._check_inertia(p)
        return robot

    def _check_inertia(self, shown: Path | None = None) -> None:
        """Fail on a singular joint-space inertia (a moving link with no mass or inertia)."""
        where = shown or self.urdf_path or self.name
        rng = np.random.default_rng(0)
        for q in (self.neutral(), self.random_configuration(rng)):
            M = self.mass_matrix(q)
            diag = np.diag(M)
            bad = np.flatnonzero(diag <= 1e-12 * max(1.0, diag.max()))
            if bad.size:
                j = self.velocity_joint(bad[0])
                raise URDFError(
                    where,
                    "moves no mass or inertia: its link (and everything after it) has zero mass "
                    "and zero inertia, so the joint-space inertia matrix is singular; expected a "
                    "positive mass or inertia on every moving link.",
                    element=f"joint '{j}'",
                )
            try:
                np.linalg.cholesky(M)
            except np.linalg.LinAlgError:
                raise URDFError(
                    where,
                    "gives a joint-space inertia matrix that is not positive definite; check the "
                    "links' masses and inertia tensors.",
                ) from None

    # ----------------------------------------------------------------------------- limits
    @property
    def lower(self) -> np.ndarray:
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def velocity_limit(self) -> np.ndarray:
        v = np.array(self.model.velocityLimit, dtype=float)
        return np.where(v > 0, v, np.inf)

    @property
    def effort_limit(self) -> np.ndarray:
        e = np.array(self.model.effortLimit, dtype=float)
        return np.where(e > 0, e, np.inf)

    @property
    def prismatic(self) -> np.ndarray:
        """bool array, shape (nv,): True for prismatic (sliding) joints, whose positions are in
        m and efforts in N."""
        out = np.zeros(self.nv, dtype=bool)
        for j in self.model.joints[1:]:
            if is_prismatic(j):
                out[j.idx_v : j.idx_v + j.nv] = True
        return out

    def units(self) -> list[tuple[str, str]]:
        """The units of each velocity DOF, for printing and labelling.

        Returns
        -------
        list of (str, str), length nv
            ``(position unit, effort unit)``: ``("rad", "N m")`` for revolute and continuous
            joints, ``("m", "N")`` for prismatic ones. Velocities and accelerations add
            ``"/s"`` and ``"/s^2"`` to the position unit.
        """
        return [("m", "N") if p else ("rad", "N m") for p in self.prismatic]

    @property
    def continuous(self) -> np.ndarray:
        """bool array, shape (nv,): True for joints whose configuration is (cos, sin)."""
        out = np.zeros(self.nv, dtype=bool)
        for j in self.model.joints[1:]:
            if j.nq == 2 and j.nv == 1:
                out[j.idx_v] = True
        return out

    def angle_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Position limits in joint coordinates (one angle per velocity DOF).

        Returns
        -------
        lower, upper : numpy.ndarray, shape (nv,)
            rad or m; ``-inf``/``inf`` for continuous joints, joints without limits, and joints
            whose lower and upper limits are equal (placeholders).
        """
        lo = np.full(self.nv, -np.inf)
        hi = np.full(self.nv, np.inf)
        lq, uq = self.lower, self.upper
        for j in self.model.joints[1:]:
            if j.nq == j.nv == 1:
                lo[j.idx_v], hi[j.idx_v] = lq[j.idx_q], uq[j.idx_q]
        # Pinocchio fills missing limits with +-max float.
        lo[lo < -1e20] = -np.inf
        hi[hi > 1e20] = np.inf
        # lower == upper is a placeholder (URDF requires <limit> on revolute joints): no range
        # would leave nothing to track, so such a joint counts as unlimited (the loader warns).
        same = lo == hi
        lo[same], hi[same] = -np.inf, np.inf
        return lo, hi

    def velocity_joint(self, iv: int) -> str:
        """Name of the joint that owns velocity index ``iv``."""
        for name, j in zip(self.joint_names, self.model.joints[1:], strict=True):
            if j.idx_v <= iv < j.idx_v + j.nv:
                return name
        raise IndexError(iv)

    @property
    def velocity_joint_names(self) -> list[str]:
        """The joint of each velocity index, (nv,): the columns a file of joint values names."""
        return [self.velocity_joint(i) for i in range(self.nv)]

    # ----------------------------------------------------------------------------- configuration
    def neutral(self) -> np.ndarray:
        """Neutral configuration, shape (nq,)."""
        return pin.neutral(self.model)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly in the joint coordinates' finite limits (seeded)."""
        lo, hi = self.angle_limits()
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        return self.configuration(rng.uniform(lo, hi))

    def configuration(self, angles: np.ndarray) -> np.ndarray:
        """Map joint coordinates to configurations.

        Parameters
        ----------
        angles : numpy.ndarray, shape (..., nv)
            One coordinate per velocity DOF (rad or m).

        Returns
        -------
        numpy.ndarray, shape (..., nq)
            ``angles`` itself when ``nq == nv``; continuous joints become ``(cos, sin)``.
        """
        angles = np.asarray(angles, dtype=float)
        if self.nq == self.nv:
            return angles
        out = np.empty(angles.shape[:-1] + (self.nq,))
        for j in self.model.joints[1:]:
            iq, iv = j.idx_q, j.idx_v
            if j.nq == 2 and j.nv == 1:
                out[..., iq] = np.cos(angles[..., iv])
                out[..., iq + 1] = np.sin(angles[..., iv])
            else:
                out[..., iq : iq + j.nq] = angles[..., iv : iv + j.nv]
        return out

    def angles(self, q: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`configuration`: shape (..., nq) -> (..., nv), angles in (-pi, pi]."""
        q = np.asarray(q, dtype=float)
        if self.nq == self.nv:
            return q
        out = np.empty(q.shape[:-1] + (self.nv,))
        for j in self.model.joints[1:]:
            iq, iv = j.idx_q, j.idx_v
            if j.nq == 2 and j.nv == 1:
                out[..., iv] = np.arctan2(q[..., iq + 1], q[..., iq])
            else:
                out[..., iv : iv + j.nv] = q[..., iq : iq + j.nq]
        return out

    def integrate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``pin.integrate``: the configuration reached from ``q`` (nq) along ``v`` (nv) in 1 s."""
        return pin.integrate(self.model, q, v)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``pin.difference``: the velocity (nv) that takes ``q0`` to ``q1`` in unit time."""
        return pin.difference(self.model, q0, q1)

    # ----------------------------------------------------------------------------- dynamics
    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics, ``pin.aba``: joint accelerations (nv,), rad/s^2 (m/s^2 prismatic)."""
        return pin.aba(self.model, self.data, q, v, tau).copy()

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics, ``pin.rnea``: ``M(q) a + C(q, v) v + G(q)``, shape (nv,), N m (N for
        prismatic joints)."""
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia ``M(q)`` by ``pin.crba``, symmetrised, shape (nv, nv)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``C(q, v) v + G(q)``, shape (nv,), N m (N for prismatic joints)."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def rnea_stiffness(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``d RNEA(q, v, a) / dq`` by ``pin.computeRNEADerivatives``, shape (nv, nv), N m/rad:
        how the torque a motion needs changes with the configuration (gravity's stiffness, the
        inertia's and Coriolis terms' change along the arm)."""
        return pin.computeRNEADerivatives(self.model, self.data, q, v, a)[0].copy()

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The Coriolis matrix ``C(q, v)`` with ``Mdot - 2C`` skew, shape (nv, nv)."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity ``G(q)``, shape (nv,), N m (N for prismatic joints)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def rnea_batch(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """RNEA over many samples: shapes (K, nq), (K, nv), (K, nv) -> (K, nv)."""
        out = np.empty((len(q), self.nv))
        model, data = self.model, self.data
        for k in range(len(q)):
            out[k] = pin.rnea(model, data, q[k], v[k], a[k])
        return out

    def copy(self) -> Robot:
        """A robot sharing nothing mutable with this one (own model and data)."""
        r = Robot(
            pin.Model(self.model),
            self.name,
            self.urdf_path,
            self.package_dirs,
            self.locked,
            self.xml,
        )
        r.tool_frame = self.tool_frame
        r.no_floor = self.no_floor
        return r

    # ----------------------------------------------------------------------------- geometry
    def geometry(self, kind: str = "visual") -> pin.GeometryModel:
        """The visual or collision geometry of the (reduced) model, built on first use.

        Meshes resolve through ``package_dirs``. A mesh file that cannot be found is replaced
        by a small box, with a warning, so that every link is still drawn.

        Parameters
        ----------
        kind : {"visual", "collision"}

        Returns
        -------
        pinocchio.GeometryModel
        """
        if kind not in ("visual", "collision"):
            raise ParameterError(
                f"The 'kind' parameter of Robot.geometry must be 'visual' or 'collision'. Got "
                f"{kind!r} instead."
            )
        if kind in self._geometry:
            return self._geometry[kind]
        if self.xml is None:
            raise URDFError(self.name, "has no URDF text to build geometry from.")
        from .urdf_check import replace_missing_meshes

        xml = replace_missing_meshes(self.xml, self.urdf_path or Path("."), self.package_dirs)
        full = pin.buildModelFromXML(xml)
        gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
        dirs = [str(d) for d in self.package_dirs]
        try:
            geom = pin.buildGeomFromUrdfString(full, xml, gtype, package_dirs=dirs)
        except (ValueError, RuntimeError) as exc:
            raise URDFError(
                self.urdf_path or self.name, f"geometry could not be loaded: {exc}"
            ) from None
        if self.locked:
            ids, q_ref = _lock_reference(self.urdf_path or self.name, full, self.locked)
            _, geom = pin.buildReducedModel(full, geom, ids, q_ref)
        self._geometry[kind] = geom
        return geom

    def scaled(self, mass_scale: float = 1.0) -> Robot:
        """A copy whose link masses and inertias are multiplied by ``mass_scale``.

        Used as a deliberately wrong nominal model for the model-based baselines.
        """
        _check_mass_scale(mass_scale, "Robot.scaled")
        return _with_scaled_inertias(
            self, [mass_scale] * (self.model.njoints - 1), f"{self.name}*{mass_scale:g}"
        )

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, joints={self.joint_names})"


def is_prismatic(joint: pin.JointModel) -> bool:
    """Whether a Pinocchio joint model slides (``JointModelPX`` ... or the unaligned one)."""
    short = joint.shortname()
    return short in ("JointModelPX", "JointModelPY", "JointModelPZ") or "Prismatic" in short


def _check_mass_scale(mass_scale: float, owner: str) -> None:
    if not np.isfinite(mass_scale) or mass_scale <= 0:
        raise ParameterError(
            f"The 'mass_scale' parameter of {owner} must be positive. Got {mass_scale} instead."
        )


def _with_scaled_inertias(robot: Robot, factors: Sequence[float], name: str) -> Robot:
    """A copy of ``robot`` named ``name`` with body ``i``'s mass and rotational inertia times
    ``factors[i - 1]``, centres of mass unchanged (:meth:`Robot.scaled`, ``perturbed``)."""
    r = robot.copy()
    for i, k in zip(range(1, r.model.njoints), factors, strict=True):
        inertia = r.model.inertias[i]
        r.model.inertias[i] = pin.Inertia(inertia.mass * k, inertia.lever, inertia.inertia * k)
    r.data = r.model.createData()
    r.name = name
    return r


def _package_search_path(urdf: Path, extra: Sequence[str | os.PathLike] | None) -> list[Path]:
    """User folders first, then the URDF's folder and its ancestors (where packages usually sit)."""
    dirs = [Path(p).expanduser() for p in (extra or [])]
    here = urdf.expanduser().resolve().parent
    dirs += [here, *here.parents]
    return dirs


@contextlib.contextmanager
def _native_stderr():
    """Capture what C++ code (urdfdom's console) writes to file descriptor 2.

    Yields a list that, on exit, holds the captured lines, so that they can go into an error
    message or a warning instead of the terminal.
    """
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no usable descriptor 2: nothing to capture
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            sys.stderr.flush()
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            lines += [
                ln.strip()
                for ln in text.splitlines()
                if ln.strip() and not ln.strip().startswith("at line")
            ]


def _check_fixed_base(path: Path, model: pin.Model) -> None:
    for jid in range(1, model.njoints):
        short = model.joints[jid].shortname()
        if any(kind in short for kind in _BASE_JOINTS):
            raise URDFError(
                path,
                f"is a {short.replace('JointModel', '').lower()} joint; rbfnn controls fixed-base "
                "arms, expected revolute, continuous or prismatic joints only (remove the "
                "floating/planar root joint, or lock it).",
                element=f"joint '{model.names[jid]}'",
            )


def _lock_reference(
    path: Path | str, model: pin.Model, locked: dict[str, float]
) -> tuple[list[int], np.ndarray]:
    """Joint ids to lock and the configuration they are locked at.

    A 1-DOF joint is held at its value (rad or m); a continuous joint (``nq = 2``) at the angle
    given, stored as ``(cos, sin)``.
    """
    q_ref = pin.neutral(model)
    ids = []
    for jname, value in locked.items():
        jid = model.getJointId(jname)
        j = model.joints[jid]
        if j.nq == 1:
            q_ref[j.idx_q] = value
        elif j.nq == 2 and j.nv == 1:
            q_ref[j.idx_q : j.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            raise URDFError(
                path,
                "can only lock 1-DOF (revolute, prismatic, continuous) joints.",
                f"joint '{jname}'",
            )
        ids.append(jid)
    return ids, q_ref


def _inertial_links(xml: str) -> set[str]:
    """Names of the links that carry an ``<inertial>`` element."""
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    root = etree.fromstring(xml.encode(), parser=parser)
    return {el.get("name") for el in root.findall("link") if el.find("inertial") is not None}


def _normalise_locks(
    path: Path, model: pin.Model, lock: Sequence[str] | dict[str, float] | None
) -> dict[str, float]:
    if not lock:
        return {}
    items = dict(lock) if isinstance(lock, dict) else dict.fromkeys(lock, 0.0)
    known = [model.names[j] for j in range(1, model.njoints)]
    for name in items:
        if name not in known:
            raise URDFError(
                path,
                f"has no movable joint named {name!r} to lock; movable joints are {known}.",
                element="lock_joints",
            )
    if len(items) == len(known):
        warnings.warn(f"{path}: every joint is locked.", stacklevel=3)
    return {k: float(v) for k, v in items.items()}
