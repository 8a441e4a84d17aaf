"""The arm of a Pinocchio model written for the peer simulators of ``rbfnn bench speed``.

Both writers keep the bodies, inertias, joint placements and axes of the model, and no
geometry, so MuJoCo and Drake integrate the same rigid-body dynamics as Pinocchio's ABA (the
tests check the accelerations against ``pin.aba``). Fixed-base arms with revolute and
prismatic joints only.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["mjcf_from_model", "urdf_from_model"]


def _axis(joint) -> tuple[str, np.ndarray]:
    """``("hinge" | "slide", unit axis)`` of a Pinocchio joint model."""
    from rbfnn.robots.robot import is_prismatic

    short = joint.shortname()
    kind = "slide" if is_prismatic(joint) else "hinge"
    for letter, vec in (("X", (1, 0, 0)), ("Y", (0, 1, 0)), ("Z", (0, 0, 1))):
        if short.endswith(letter) and "Unaligned" not in short and "Unbounded" not in short:
            return kind, np.array(vec, dtype=float)
        if short.endswith("Unbounded" + letter):
            return "hinge", np.array(vec, dtype=float)
    return kind, np.asarray(joint.extract().axis, dtype=float)


def _nums(xs) -> str:
    return " ".join(f"{float(x):.12g}" for x in xs)


def _inertial(inertia: pin.Inertia) -> tuple[float, np.ndarray]:
    """Mass (kg, floored at 1e-9 so that a massless link still parses) and the six entries
    ``(ixx, iyy, izz, ixy, ixz, iyz)`` of the rotational inertia about the centre of mass."""
    I = inertia.inertia
    return max(inertia.mass, 1e-9), np.array((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))


def mjcf_from_model(model: pin.Model) -> str:
    """An MJCF string with one body and one joint per Pinocchio joint, contacts off, RK4 at 1 ms."""
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, indent: str) -> str:
        M = model.jointPlacements[j]
        quat = pin.Quaternion(M.rotation)
        inertia = model.inertias[j]
        mass, full = _inertial(inertia)
        kind, axis = _axis(model.joints[j])
        s = (
            f'{indent}<body name="b{j}" pos="{_nums(M.translation)}" '
            f'quat="{_nums((quat.w, quat.x, quat.y, quat.z))}">\n'
            f'{indent}  <inertial pos="{_nums(inertia.lever)}" '
            f'mass="{mass:.12g}" fullinertia="{_nums(full)}"/>\n'
            f'{indent}  <joint name="j{j}" type="{kind}" axis="{_nums(axis)}"/>\n'
        )
        for c in children.get(j, []):
            s += body(c, indent + "  ")
        return s + f"{indent}</body>\n"

    g = model.gravity.linear
    bodies = "".join(body(c, "    ") for c in children.get(0, []))
    motors = "".join(f'    <motor joint="j{j}" gear="1"/>\n' for j in range(1, model.njoints))
    return (
        '<mujoco model="rbfnn-peer">\n'
        '  <compiler angle="radian" inertiafromgeom="false"/>\n'
        f'  <option timestep="0.001" integrator="RK4" gravity="{g[0]} {g[1]} {g[2]}">\n'
        '    <flag contact="disable"/>\n  </option>\n'
        f"  <worldbody>\n{bodies}  </worldbody>\n"
        f"  <actuator>\n{motors}  </actuator>\n</mujoco>\n"
    )


def urdf_from_model(model: pin.Model) -> str:
    """A URDF string with one link and one joint per Pinocchio joint, welded to ``world``.

    Revolute joints are written as ``continuous`` and prismatic ones with unreachable limits:
    the peers compare the cost of a step, and joint limits are not part of the plant here.
    """
    links = ['  <link name="l0"/>']
    joints = ['  <joint name="weld" type="fixed"><parent link="world"/><child link="l0"/></joint>']
    for j in range(1, model.njoints):
        M = model.jointPlacements[j]
        inertia = model.inertias[j]
        mass, (ixx, iyy, izz, ixy, ixz, iyz) = _inertial(inertia)
        kind, axis = _axis(model.joints[j])
        links.append(
            f'  <link name="l{j}"><inertial><origin xyz="{_nums(inertia.lever)}"/>'
            f'<mass value="{mass:.12g}"/><inertia ixx="{ixx:.12g}" iyy="{iyy:.12g}" '
            f'izz="{izz:.12g}" ixy="{ixy:.12g}" ixz="{ixz:.12g}" iyz="{iyz:.12g}"/>'
            "</inertial></link>"
        )
        slide = kind == "slide"
        limit = '<limit effort="1e9" velocity="1e9" lower="-1e9" upper="1e9"/>' if slide else ""
        joints.append(
            f'  <joint name="j{j}" type="{"prismatic" if slide else "continuous"}">'
            f'<parent link="l{model.parents[j]}"/><child link="l{j}"/>'
            f'<origin xyz="{_nums(M.translation)}" rpy="{_nums(pin.rpy.matrixToRpy(M.rotation))}"/>'
            f'<axis xyz="{_nums(axis)}"/>{limit}</joint>'
        )
    return (
        '<?xml version="1.0"?>\n<robot name="rbfnn-peer">\n'
        + "\n".join(links + joints)
        + "\n</robot>\n"
    )
