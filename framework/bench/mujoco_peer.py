"""The peer measurement of ``rbfnn bench speed``: MuJoCo stepping the same arm from Python.

Used only when the optional ``mujoco`` package is installed. The MJCF is written from the
Pinocchio model (the same bodies, inertias and joint axes), so both simulators integrate the
same rigid-body dynamics; MuJoCo uses its own RK4 at 1 ms and a Python PD controller writes
``data.ctrl`` before every ``mj_step``, the usual MuJoCo Python loop.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

__all__ = ["mjcf_from_model", "mujoco_step_us"]


def _axis(joint) -> tuple[str, np.ndarray]:
    short = joint.shortname()
    kind = "slide" if "Prismatic" in short else "hinge"
    for letter, vec in (("X", (1, 0, 0)), ("Y", (0, 1, 0)), ("Z", (0, 0, 1))):
        if short.endswith(letter) and "Unaligned" not in short and "Unbounded" not in short:
            return kind, np.array(vec, dtype=float)
        if short.endswith("Unbounded" + letter):
            return "hinge", np.array(vec, dtype=float)
    return kind, np.asarray(joint.extract().axis, dtype=float)


def _nums(xs) -> str:
    return " ".join(f"{float(x):.12g}" for x in xs)


def mjcf_from_model(model: pin.Model) -> str:
    """An MJCF string with one body and one joint per Pinocchio joint (fixed-base arms)."""
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, indent: str) -> str:
        M = model.jointPlacements[j]
        quat = pin.Quaternion(M.rotation)
        inertia = model.inertias[j]
        I = inertia.inertia
        mass = max(inertia.mass, 1e-9)
        kind, axis = _axis(model.joints[j])
        full = _nums((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))
        s = (
            f'{indent}<body name="b{j}" pos="{_nums(M.translation)}" '
            f'quat="{_nums((quat.w, quat.x, quat.y, quat.z))}">\n'
            f'{indent}  <inertial pos="{_nums(inertia.lever)}" '
            f'mass="{mass:.12g}" fullinertia="{full}"/>\n'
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


def mujoco_step_us(robot, seconds: float = 2.0) -> float:
    """Microseconds per 1 ms MuJoCo RK4 step with a Python PD controller in the loop.

    The controller is the framework's PD law, ``K2 (e' + K1 e)`` with the default gains
    (:func:`rbfnn.defaults.default_gains`), so both loops do the same control arithmetic.
    """
    import mujoco
    from rbfnn.defaults import default_gains

    from .speed import reference_for

    if robot.nq != robot.nv:
        raise ValueError("the MuJoCo peer handles revolute/prismatic arms only")
    m = mujoco.MjModel.from_xml_string(mjcf_from_model(robot.model))
    d = mujoco.MjData(m)
    traj = reference_for(robot)
    K1, K2 = default_gains(robot, traj, m.opt.timestep)
    n = int(round(seconds / m.opt.timestep))
    qd, vd, _ = traj.evaluate(np.arange(n) * m.opt.timestep)
    d.qpos[:] = qd[0]
    d.qvel[:] = vd[0]
    t0 = time.perf_counter()
    for k in range(n):
        d.ctrl[:] = K2 * (vd[k] - d.qvel + K1 * (qd[k] - d.qpos))
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / n * 1e6
