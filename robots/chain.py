"""Generated n-joint serial arms, written as URDF through yourdfpy.

:func:`chain` builds an arm of any size for the scaling experiments: the desired trajectory of an
n-joint arm is a closed curve in 3n-D whatever n is, so RBFNN-O's node count need not grow with
n. The arm is meant to be physically plausible rather than any real robot:

- every link is an aluminium tube along its frame's z axis, tapering from the base to the tip,
  with a solid actuator (a short cylinder) at its proximal joint; masses and inertia tensors
  follow from those solids, so they are positive definite and satisfy the triangle
  inequality;
- joint axes are those of real arms: the first joint turns about the vertical, each later one
  either bends the arm (an axis across the link, x or y) or twists it (about the link, z),
  never two twists in a row;
- each link is mounted on the previous one with a fixed bend of 15 to 45 degrees across it, so
  that the zero configuration is a curled arm rather than a straight column: in a straight
  column every twist axis lies on the vertical, which makes the joint-space inertia matrix
  nearly singular exactly where references are centred;
- each joint is driven through a gearbox of ratio ``gear_ratio`` (default 100) by a rotor of a
  tenth of its actuator's mass and a third of its radius, or by the larger rotor that a motor
  rated at the joint's effort limit over the ratio needs: by the geometric similarity of
  motors, ``J = J_ref (T / 1 N m)^(5/3)`` (torque grows as the cube of the size, inertia as
  the fifth power), with ``J_ref`` = :data:`ROTOR_INERTIA_1NM`, the order of an industrial
  servo motor of 1 N m. The rotor's reflected inertia ``J N^2`` is the joint's armature
  (``model.armature``, which Pinocchio adds to the joint-space inertia in CRBA, RNEA and
  ABA). It dominates the heavily loaded joints of a long arm, as in real geared arms, and
  without it a long chain's inertia matrix is so ill-conditioned that no decentralised
  feedback can be fast at a 1 kHz sampling rate. URDF has no armature element, so the file
  written by :func:`chain_urdf` does not carry it: load arms through :func:`chain` (or
  ``rbfnn.robots.load("chain12")``), or set ``robot.model.armature`` from
  :func:`chain_spec`;
- position limits are +-(0.6..0.9) pi, velocity limits grow from 2 rad/s at the base to
  3.5 rad/s at the tip, and each effort limit is twice the gravity torque of the arm beyond the
  joint held horizontal.

All random choices come from ``numpy.random.default_rng(seed)``: one seed, one arm.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from rbfnn.errors import ParameterError
from rbfnn.validation import check_choice, check_int

from .robot import Robot

__all__ = ["chain", "chain_urdf", "ChainSpec", "ROTOR_INERTIA_1NM", "MAX_CHAIN_JOINTS"]

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_G = 9.81

#: Rotor inertia of a servo motor of 1 N m rated torque, kg m^2 (the generated chains' motors
#: scale from it as ``T^(5/3)``).
ROTOR_INERTIA_1NM = 5e-5


@dataclass(frozen=True)
class ChainSpec:
    """The numbers a generated chain is made of (all SI units).

    Attributes
    ----------
    lengths, radii : numpy.ndarray, shape (n,)
        Link lengths and outer tube radii, m.
    axes : list of str, length n
        Joint axes in the link frames, ``"x"``, ``"y"`` or ``"z"`` (z runs along the link).
    bends : numpy.ndarray, shape (n, 3)
        Roll-pitch-yaw of each joint's mounting on the previous link, rad (zero for joint 1).
    masses : numpy.ndarray, shape (n,)
        Link masses (tube plus actuator), kg.
    coms : numpy.ndarray, shape (n, 3)
        Centres of mass in the link frames, m.
    inertias : numpy.ndarray, shape (n, 3, 3)
        Rotational inertia about the centre of mass, kg m^2.
    limits : numpy.ndarray, shape (n,)
        Symmetric position limits, rad.
    velocity, effort : numpy.ndarray, shape (n,)
        Velocity (rad/s) and effort (N m) limits.
    armature : numpy.ndarray, shape (n,)
        Reflected rotor inertia of each joint, kg m^2.
    """

    lengths: np.ndarray
    radii: np.ndarray
    axes: list[str]
    bends: np.ndarray
    masses: np.ndarray
    coms: np.ndarray
    inertias: np.ndarray
    limits: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    armature: np.ndarray


#: Most joints of a generated chain. Generating, loading and setting up a chain grows faster
#: than n^2 (measured: a 256-joint chain is ready to run in 30 s, a 512-joint one in 2 min),
#: and a larger one would take hours before its first tick.
MAX_CHAIN_JOINTS = 256


def _check(n: int, link_length: float, radius: tuple[float, float], density: float) -> None:
    check_int(n, "n", "chain")
    if n > MAX_CHAIN_JOINTS:
        raise ParameterError(
            f"The 'n' parameter of chain must be at most {MAX_CHAIN_JOINTS} joints (a larger "
            f"chain takes hours to generate and set up). Got {n} instead."
        )
    for name, val in (("link_length", link_length), ("density", density)):
        if not np.isfinite(val) or val <= 0:
            raise ParameterError(
                f"The '{name}' parameter of chain must be positive. Got {val!r} instead."
            )
    r0, r1 = radius
    if not (np.isfinite(r0) and np.isfinite(r1) and r0 > 0 and r1 > 0):
        raise ParameterError(
            f"The 'radius' parameter of chain must be two positive radii (base, tip) in m. Got "
            f"{radius!r} instead."
        )


def _axes(n: int, rng: np.random.Generator, pattern: str) -> list[str]:
    check_choice(pattern, "axes", "chain", ("random", "alternating", "planar"))
    if pattern == "alternating":
        return ["z" if i % 2 == 0 else "y" for i in range(n)]
    if pattern == "planar":
        return ["y"] * n
    out = ["z"]
    for _ in range(1, n):
        choices = ["x", "y"] if out[-1] == "z" else ["x", "y", "z"]
        out.append(str(rng.choice(choices)))
    return out


def chain_spec(
    n: int,
    *,
    seed: int = 0,
    link_length: float = 0.2,
    radius: tuple[float, float] = (0.05, 0.02),
    density: float = 2700.0,
    axes: str = "random",
    gear_ratio: float = 100.0,
) -> ChainSpec:
    """The geometry, inertia and limits of a generated chain (see :func:`chain`)."""
    _check(n, link_length, radius, density)
    if not np.isfinite(gear_ratio) or gear_ratio < 0:
        raise ParameterError(
            f"The 'gear_ratio' parameter of chain must be >= 0 (0: no armature). Got "
            f"{gear_ratio!r} instead."
        )
    rng = np.random.default_rng(seed)
    lengths = link_length * rng.uniform(0.8, 1.2, n)
    taper = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    radii = (radius[0] + (radius[1] - radius[0]) * taper) * rng.uniform(0.9, 1.1, n)
    ax = _axes(n, rng, axes)
    masses = np.empty(n)
    coms = np.empty((n, 3))
    inertias = np.empty((n, 3, 3))
    for i, (L, r) in enumerate(zip(lengths, radii, strict=True)):
        # Tube with a wall of a fifth of its radius, centred half-way along the link.
        ri = 0.8 * r
        mt = density * np.pi * (r**2 - ri**2) * L
        it = np.diag([(3 * (r**2 + ri**2) + L**2) / 12, (3 * (r**2 + ri**2) + L**2) / 12, 0.0])
        it[2, 2] = (r**2 + ri**2) / 2
        tube = pin.Inertia(mt, np.array([0.0, 0.0, L / 2]), mt * it)
        # Actuator at the joint: a solid cylinder of radius 1.1 r and length 2 r, of a denser
        # mix (steel, copper) than the tube.
        ra, la = 1.1 * r, 2.0 * r
        ma = 1.5 * density * np.pi * ra**2 * la
        ia = np.diag([(3 * ra**2 + la**2) / 12, (3 * ra**2 + la**2) / 12, ra**2 / 2]) * ma
        body = tube + pin.Inertia(ma, np.zeros(3), ia)
        masses[i] = body.mass
        coms[i] = body.lever
        inertias[i] = body.inertia
    limits = np.pi * rng.uniform(0.6, 0.9, n)
    velocity = 2.0 + 1.5 * (taper if n > 1 else np.zeros(1))
    # Gravity torque of the arm beyond joint i, stretched out horizontally.
    reach = np.concatenate(([0.0], np.cumsum(lengths)))
    effort = np.empty(n)
    for i in range(n):
        arm = reach[i:-1] - reach[i] + coms[i:, 2]
        effort[i] = 2.0 * _G * float(masses[i:] @ arm)
    effort = np.maximum(np.ceil(effort), 1.0)
    bends = np.zeros((n, 3))
    for i in range(1, n):
        bends[i, rng.integers(0, 2)] = rng.choice([-1.0, 1.0]) * rng.uniform(np.pi / 12, np.pi / 4)
    # The rotor: the one the actuator's housing holds (a tenth of its mass, a third of its
    # radius), or the larger one a motor rated at effort / N needs (geometric similarity);
    # seen through the gearbox as J N^2.
    ra = 1.1 * radii
    housed = 0.5 * (0.1 * 1.5 * density * np.pi * ra**2 * 2.0 * radii) * (ra / 3) ** 2
    rated = ROTOR_INERTIA_1NM * (effort / max(float(gear_ratio), 1e-12)) ** (5.0 / 3.0)
    armature = np.maximum(housed, rated) * float(gear_ratio) ** 2
    return ChainSpec(
        lengths, radii, ax, bends, masses, coms, inertias, limits, velocity, effort, armature
    )


def chain_urdf(
    n: int,
    *,
    seed: int = 0,
    link_length: float = 0.2,
    radius: tuple[float, float] = (0.05, 0.02),
    density: float = 2700.0,
    axes: str = "random",
    name: str | None = None,
) -> str:
    """The URDF text of a generated n-joint serial arm, written by yourdfpy.

    Parameters
    ----------
    n : int
        Number of revolute joints (tested up to 100).
    seed : int
        Seed of every random choice (lengths, radii, axes, limits).
    link_length : float
        Mean link length, m; each link is drawn in ``[0.8, 1.2] * link_length``.
    radius : (float, float)
        Outer tube radius at the base and at the tip, m (each link +-10 %).
    density : float
        Density of the tubes, kg/m^3 (aluminium: 2700); actuators are 1.5 times denser.
    axes : {"random", "alternating", "planar"}
        ``"random"``: seeded choice (first about the vertical, no two twists in a row);
        ``"alternating"``: z, y, z, y, ...; ``"planar"``: every axis y (a planar arm).
    name : str, optional
        The robot's name; default ``"chain<n>"`` (``"chain<n>-s<seed>"`` for seed != 0).

    Returns
    -------
    str
        URDF (XML) text with links ``base_link``, ``link1`` .. ``link<n>``, ``tool``, joints
        ``joint1`` .. ``joint<n>`` and ``tool_joint`` (fixed).
    """
    spec = chain_spec(
        n, seed=seed, link_length=link_length, radius=radius, density=density, axes=axes
    )
    return _urdf_text(spec, name or _default_name(n, seed))


def _default_name(n: int, seed: int) -> str:
    return f"chain{n}" if seed == 0 else f"chain{n}-s{seed}"


def _urdf_text(spec: ChainSpec, name: str) -> str:
    """The URDF of ``spec``, written by yourdfpy (see :func:`chain_urdf`)."""
    import yourdfpy as y

    grey = y.Material(name="grey", color=y.Color(rgba=np.array([0.6, 0.6, 0.65, 1.0])))
    blue = y.Material(name="blue", color=y.Color(rgba=np.array([0.2, 0.4, 0.8, 1.0])))
    orange = y.Material(name="orange", color=y.Color(rgba=np.array([0.9, 0.5, 0.1, 1.0])))

    def at(xyz, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
        T[:3, 3] = xyz
        return T

    base_geom = y.Geometry(cylinder=y.Cylinder(radius=1.6 * spec.radii[0], length=0.1))
    links = [
        y.Link(
            name="base_link",
            visuals=[
                y.Visual(name="base", origin=at([0, 0, 0.05]), geometry=base_geom, material=grey)
            ],
        )
    ]
    joints = []
    parent, z0 = "base_link", 0.1
    for i in range(len(spec.lengths)):
        L, r = float(spec.lengths[i]), float(spec.radii[i])
        tube = y.Geometry(cylinder=y.Cylinder(radius=r, length=L))
        motor = y.Geometry(cylinder=y.Cylinder(radius=1.1 * r, length=2.0 * r))
        # The motor is drawn with its axis along the joint axis.
        rot = {"x": (0.0, np.pi / 2, 0.0), "y": (np.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}
        Tm = np.eye(4)
        Tm[:3, :3] = pin.rpy.rpyToMatrix(*rot[spec.axes[i]])
        child = f"link{i + 1}"
        links.append(
            y.Link(
                name=child,
                inertial=y.Inertial(
                    origin=at(spec.coms[i]), mass=float(spec.masses[i]), inertia=spec.inertias[i]
                ),
                visuals=[
                    y.Visual(
                        name=f"{child}_tube", origin=at([0, 0, L / 2]), geometry=tube, material=grey
                    ),
                    y.Visual(name=f"{child}_motor", origin=Tm, geometry=motor, material=blue),
                ],
                collisions=[
                    y.Collision(name=f"{child}_tube", origin=at([0, 0, L / 2]), geometry=tube)
                ],
            )
        )
        lim = float(spec.limits[i])
        joints.append(
            y.Joint(
                name=f"joint{i + 1}",
                type="revolute",
                parent=parent,
                child=child,
                origin=at([0, 0, z0], spec.bends[i]),
                axis=np.array(_AXES[spec.axes[i]]),
                limit=y.Limit(
                    effort=float(spec.effort[i]),
                    velocity=float(spec.velocity[i]),
                    lower=-lim,
                    upper=lim,
                ),
            )
        )
        parent, z0 = child, L
    tip = y.Geometry(sphere=y.Sphere(radius=float(spec.radii[-1])))
    links.append(
        y.Link(
            name="tool",
            visuals=[y.Visual(name="tool", origin=np.eye(4), geometry=tip, material=orange)],
        )
    )
    joints.append(
        y.Joint(name="tool_joint", type="fixed", parent=parent, child="tool", origin=at([0, 0, z0]))
    )
    robot = y.Robot(name=name, links=links, joints=joints, materials=[grey, blue, orange])
    urdf = y.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    text = urdf.write_xml_string()
    return text.decode("utf-8") if isinstance(text, bytes) else text


def chain(
    n: int,
    *,
    seed: int = 0,
    path: str | os.PathLike | None = None,
    link_length: float = 0.2,
    radius: tuple[float, float] = (0.05, 0.02),
    density: float = 2700.0,
    axes: str = "random",
    gear_ratio: float = 100.0,
    name: str | None = None,
    **kwargs,
) -> Robot:
    """A generated n-joint serial arm (see the module notes and :func:`chain_urdf`).

    Parameters
    ----------
    n : int
        Number of revolute joints.
    seed : int
        One seed, one arm.
    path : str or os.PathLike, optional
        Write the URDF there (and keep it as ``robot.urdf_path``). Default: the URDF is only
        kept in memory (``robot.xml``).
    link_length, radius, density, axes, name
        See :func:`chain_urdf`.
    gear_ratio : float
        Gearbox ratio ``N`` of every joint; the armature is ``N^2`` times the rotor inertia
        (see the module notes; 0: no armature).
    **kwargs
        Passed to :meth:`Robot.from_urdf` (``lock_joints``).

    Returns
    -------
    Robot
        With ``tool_frame == "tool"`` and ``model.armature`` set.
    """
    spec = chain_spec(
        n,
        seed=seed,
        link_length=link_length,
        radius=radius,
        density=density,
        axes=axes,
        gear_ratio=gear_ratio,
    )
    robot_name = name or _default_name(n, seed)
    xml = _urdf_text(spec, robot_name)
    if path is not None:
        from rbfnn.io import write_text

        p = write_text(Path(path), xml)
        robot = Robot.from_urdf(p, name=robot_name, **kwargs)
    else:
        with tempfile.TemporaryDirectory(prefix="rbfnn-chain-") as tmp:
            p = Path(tmp) / f"{robot_name}.urdf"
            p.write_text(xml)
            robot = Robot.from_urdf(p, name=robot_name, **kwargs)
        robot.urdf_path = None
        robot.package_dirs = []
    robot.tool_frame = "tool"
    robot.no_floor = "a generated chain: no table was designed for it"
    # Armature by joint name, so that locked joints drop out of it.
    robot.model.armature = np.array([spec.armature[int(j[5:]) - 1] for j in robot.joint_names])
    robot.data = robot.model.createData()
    return robot
