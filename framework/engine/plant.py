"""The simulated arm and its forward dynamics, for one run or for a lockstep batch.

A plant backend is the one object that turns a held torque into the next state over one
control period: ``hold(...)`` gives the loop its ``advance(q, v, tau) -> (q, v)``. Pinocchio's
RK4 over ABA is the reference (:class:`PlantStep`); MuJoCo is the other engine
(:class:`~.mujoco_plant.MujocoStep`, with ``Plant(..., engine="mujoco")``), imported only when
a run asks for it.

What differs between one run and a batch on Pinocchio's side is only how the accelerations are
computed: one ``pin.aba`` call per stage for one run, one ``pin.abaInParallel`` call over a
``pin.ModelPool`` for B runs of one arm. :class:`PlantStep` wraps either behind the same three
calls the integrators use: ``accel(q, v, tau)``, ``add(q, dq)`` and ``error(model, q, q_des)``.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..validation import as_gain, check_choice, check_positive_scalar
from .configuration import position_error
from .integrators import Step, hold_step

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from .mujoco_plant import MujocoArm, MujocoStep

__all__ = [
    "ENGINES",
    "Plant",
    "friction_torque",
    "torque_limits",
    "mujoco_steps",
    "PlantStep",
    "plant_step",
]

#: The plant's engines: Pinocchio's ABA under rbfnn's integrators, or MuJoCo's ``mj_step``.
ENGINES = ("pinocchio", "mujoco")


class Plant:
    """The simulated arm: a robot plus what its URDF does not know.

    Parameters
    ----------
    robot : Robot
        Rigid-body model integrated by ABA (e.g. with a payload added, see
        :func:`rbfnn.robots.with_payload`).
    viscous : float or array_like, shape (nv,)
        Viscous joint friction, N m s/rad: ``tau_f = -viscous * v``.
    coulomb : float or array_like, shape (nv,)
        Coulomb friction, N m: ``tau_f = -coulomb * tanh(v / coulomb_eps)`` (smoothed so that
        RK4 sees a differentiable right-hand side).
    coulomb_eps : float
        Velocity scale of the smoothing, rad/s.
    engine : {"pinocchio", "mujoco"}
        Who integrates the arm: Pinocchio's ABA under the run's integrator (the reference), or
        MuJoCo's ``mj_step`` (the ``mujoco`` extra), whose state is then what the controller
        sees and the metrics use.
    mjcf : str or os.PathLike, optional
        MuJoCo only: the user's own MJCF file, whose joints are matched to ``robot``'s by name
        (same kind, axis and range; see :mod:`rbfnn.engine.mujoco_plant`). Its bodies,
        damping, armature, frictionloss, joint limits, gravity and contacts act; its
        actuators are off, as the torque goes in through ``qfrc_applied``. ``viscous`` and
        ``coulomb`` add to its damping and frictionloss; ``robot``'s payload does not act.
        Default: an MJCF written from ``robot``'s model (:func:`rbfnn.engine.mjcf.mjcf_from_model`:
        its inertias, payload included, and ``model.armature``), with ``viscous`` as MuJoCo's
        damping (the same law) and ``coulomb`` as its frictionloss (a dry-friction
        constraint, not the tanh law: the two engines differ there), no joint limits.
    mujoco_integrator : {"RK4", "Euler", "implicit", "implicitfast"}
        MuJoCo's integrator (case-insensitive). With ``"RK4"`` and the timestep of the
        Pinocchio plant, the two engines integrate the same equations.
    mujoco_timestep : float, optional
        MuJoCo's step, s; it must divide the control period. Default: ``control_dt /
        substeps``, the Pinocchio plant's substep.
    known_coulomb : float or array_like, shape (nv,), optional
        The dry friction the controllers are told of, N m (N): an identification's estimate
        (:mod:`rbfnn.identification`). It does not act on the plant; ``coulomb`` does, unknown
        to the controllers. See :attr:`dry_friction`.

    Raises
    ------
    rbfnn.errors.ParameterError
        A bad value; the MuJoCo plant without the ``mujoco`` extra; an MJCF file that does not
        load or whose joints do not match ``robot``'s.
    """

    def __init__(
        self,
        robot: Robot,
        viscous: Any = 0.0,
        coulomb: Any = 0.0,
        coulomb_eps: float = 1e-2,
        *,
        engine: str = "pinocchio",
        mjcf: str | os.PathLike | None = None,
        mujoco_integrator: str = "RK4",
        mujoco_timestep: float | None = None,
        known_coulomb: Any = None,
    ) -> None:
        self.robot = robot
        self.known_coulomb = (
            None
            if known_coulomb is None
            else as_gain(known_coulomb, "known_coulomb", "Plant", robot.nv, allow_zero=True)
        )
        self.viscous = as_gain(viscous, "viscous", "Plant", robot.nv, allow_zero=True)
        self.coulomb = as_gain(coulomb, "coulomb", "Plant", robot.nv, allow_zero=True)
        self.coulomb_eps = check_positive_scalar(coulomb_eps, "coulomb_eps", "Plant")
        self.engine = check_choice(engine, "engine", "Plant", ENGINES)
        self.mjcf = None if mjcf is None else Path(mjcf)
        self.mujoco_integrator = mujoco_integrator
        self.mujoco_timestep = mujoco_timestep
        #: The compiled MuJoCo model and its joints' map to the arm's (MuJoCo only).
        self.mujoco: MujocoArm | None = None
        if self.engine == "pinocchio":
            for name, value, unset in (
                ("mjcf", mjcf, None),
                ("mujoco_integrator", mujoco_integrator, "RK4"),
                ("mujoco_timestep", mujoco_timestep, None),
            ):
                if value != unset:
                    raise ParameterError(
                        f"The '{name}' parameter of Plant sets the MuJoCo plant; it needs "
                        f"engine='mujoco'. Got engine='pinocchio' instead."
                    )
            return
        from .mujoco_plant import MujocoArm, integrator_name

        self.mujoco_integrator = integrator_name(mujoco_integrator, "Plant")
        if mujoco_timestep is not None:
            self.mujoco_timestep = check_positive_scalar(mujoco_timestep, "mujoco_timestep",
                                                         "Plant")  # fmt: skip
        self.mujoco = MujocoArm.build(robot, self.viscous, self.coulomb, self.mjcf)

    @property
    def has_friction(self) -> bool:
        return bool(self.viscous.any() or self.coulomb.any())

    @property
    def dry_friction(self) -> np.ndarray | None:
        """Each joint's dry friction as far as the controllers may know it, N m (N), shape
        (nv,): what the arm's description declares (a user's MJCF's ``frictionloss``) and
        ``known_coulomb`` (an identification's); None where there is none. ``coulomb`` acts
        on the plant unknown, and is not in it. The engine gives it to
        :meth:`rbfnn.Controller.setup`."""
        dry = np.zeros(self.robot.nv)
        if self.mujoco is not None and self.mjcf is not None:
            arm = self.mujoco
            # The file's own frictionloss: the compiled model's, less the coulomb added to it.
            dry += np.asarray(arm.model.dof_frictionloss[arm.dof], dtype=float) - self.coulomb
        if self.known_coulomb is not None:
            dry += self.known_coulomb
        dry = np.maximum(dry, 0.0)
        return dry if dry.any() else None

    def params(self) -> dict[str, Any]:
        out = {
            "robot": self.robot.name,
            "viscous": self.viscous.tolist(),
            "coulomb": self.coulomb.tolist(),
            "coulomb_eps": self.coulomb_eps,
        }
        armature = self.robot.model.armature
        if np.any(armature):
            out["armature"] = np.asarray(armature).tolist()
        if self.mujoco is not None:
            out.update(
                engine="mujoco",
                mjcf=None if self.mjcf is None else str(self.mjcf),
                mujoco_integrator=self.mujoco_integrator,
                mujoco_timestep=self.mujoco_timestep,
            )
        return out

    def check(self, control_dt: float, substeps: int, integrator: str, owner: str) -> None:
        """Check that this plant can run at ``control_dt`` with ``substeps`` and ``integrator``
        (the run's settings; :func:`~.checks.check_run` calls this before any work).

        Raises
        ------
        rbfnn.errors.ParameterError
            A MuJoCo plant with the run's integrator other than ``"rk4"`` (MuJoCo integrates
            with its own ``mujoco_integrator``), or a ``mujoco_timestep`` that does not divide
            the control period into ``substeps`` steps.
        """
        if self.mujoco is None:
            return
        if integrator != "rk4":
            raise ParameterError(
                f"The 'integrator' parameter of {owner} sets the Pinocchio plant's integrator; "
                f"a MuJoCo plant integrates with its own mujoco_integrator "
                f"({self.mujoco_integrator!r}). Got {integrator!r} instead."
            )
        self.mujoco_steps(control_dt, substeps)

    def mujoco_steps(self, control_dt: float, substeps: int) -> tuple[int, float]:
        """MuJoCo's steps per control period and its timestep, s (:func:`mujoco_steps`)."""
        return mujoco_steps(self.mujoco_timestep, control_dt, substeps, "Plant")

    def with_armature(self, armature: np.ndarray) -> Plant:
        """This plant on a copy of its arm whose joints carry ``armature`` more rotor inertia.

        Parameters
        ----------
        armature : numpy.ndarray, shape (nv,)
            Reflected rotor inertia added to ``model.armature`` (which Pinocchio's ABA
            includes), kg m^2 (kg on a prismatic joint).
        """
        from rbfnn.robots import with_armature

        robot = with_armature(self.robot, armature)
        if self.mujoco is None:
            return Plant(robot, self.viscous, self.coulomb, self.coulomb_eps,
                         known_coulomb=self.known_coulomb)  # fmt: skip
        out = copy.copy(self)
        out.robot = robot
        out.mujoco = self.mujoco.with_armature(armature)
        return out


def mujoco_steps(
    timestep: float | None, control_dt: float, substeps: int, owner: str, kind: str = "parameter"
) -> tuple[int, float]:
    """MuJoCo's steps per control period and its timestep, s: ``substeps`` steps of
    ``control_dt / substeps``, or ``control_dt / timestep`` steps when ``timestep`` is set
    (a whole number, and ``substeps`` 1 or that number).

    Raises
    ------
    rbfnn.errors.ParameterError
        ``timestep`` (the 'mujoco_timestep' ``kind`` of ``owner``) does not divide the control
        period so.
    """
    if timestep is None:
        return substeps, control_dt / substeps
    n = max(1, int(round(control_dt / timestep)))
    if abs(n * timestep - control_dt) > 1e-9 * control_dt or substeps not in (1, n):
        raise ParameterError(
            f"The 'mujoco_timestep' {kind} of {owner} must divide the control period "
            f"({control_dt:g} s) into a whole number of steps"
            + (f", {substeps} as 'substeps' asks" if substeps != 1 else "")
            + f". Got {timestep:g} s instead."
        )
    return n, timestep


def friction_torque(viscous, coulomb, eps, v: np.ndarray) -> np.ndarray:
    """Joint friction ``-viscous v - coulomb tanh(v / eps)``, N m, for velocities (..., nv)."""
    return -viscous * v - coulomb * np.tanh(v / eps)


def torque_limits(robot: Robot, torque_limit: Any, owner: str = "simulate") -> np.ndarray | None:
    """The saturation limits of ``torque_limit``: (nv,) N m, or None for no saturation.

    True gives the URDF's effort limits of ``robot``; an array is validated as a positive gain.
    """
    if torque_limit is False or torque_limit is None:
        return None
    if torque_limit is True:
        return robot.effort_limit
    return as_gain(torque_limit, "torque_limit", owner, robot.nv)


def plant_step(plants: Sequence[Plant], batched: bool, threads: int = 1) -> PlantStep | MujocoStep:
    """The plant's side of a run: :class:`PlantStep` (Pinocchio), or MuJoCo's when the plants
    are MuJoCo's (every plant of a run has one engine, :func:`~.checks.check_run` checks)."""
    if plants[0].mujoco is None:
        return PlantStep(plants, batched, threads)
    from .mujoco_plant import MujocoStep

    return MujocoStep(plants, batched)


class PlantStep:
    """The plant's side of one simulation tick, for one run or for B runs in lockstep.

    Parameters
    ----------
    plants : sequence of Plant
        One per run; all of one arm (same nq, nv).
    batched : bool
        Step B runs with (B, n) arrays; otherwise the one plant with (n,) arrays.
    threads : int
        Threads of ``pin.abaInParallel`` (batch only).

    Attributes
    ----------
    accel : callable
        ``accel(q, v, tau) -> a``: forward dynamics with the plant's friction, (n,) or (B, n).
    add : callable
        ``add(q, dq) -> q'``: ``pin.integrate`` (run by run on a manifold).
    error : callable
        ``error(model, q, q_des) -> e``: ``pin.difference(q, q_des)`` (run by run on a
        manifold), the position error the controller sees.
    """

    def __init__(self, plants: Sequence[Plant], batched: bool, threads: int = 1) -> None:
        first = plants[0].robot
        self.model = first.model
        self.nq, self.nv = first.nq, first.nv
        self.error = position_error(first.model, batched, len(plants))
        if not batched:
            plant = plants[0]
            self.accel = _one_accel(plant)
            self.add = partial(pin.integrate, plant.robot.model)
            return
        B = len(plants)
        self.accel = _BatchAccel(plants, B, threads)
        self.add = np.add if self.nq == self.nv else self._add_each

    def hold(self, integrator: str, dt: float, substeps: int, q: np.ndarray, v: np.ndarray) -> Step:
        """The plant over one hold interval from the state ``q``, ``v``: ``advance(q, v, tau)
        -> (q, v)``, ``substeps`` steps of ``INTEGRATORS[integrator]``."""
        return hold_step(integrator, self.accel, self.add, dt, substeps, v.shape)

    def quiet(self) -> nullcontext:
        """A context for the tick loop (MuJoCo's silences its warnings); nothing here."""
        return nullcontext()

    def meta(self, b: int, n_done: int, dt: float) -> dict[str, Any]:
        """What run ``b``'s result records of the plant beyond its settings: nothing here."""
        return {}

    def _add_each(self, Q: np.ndarray, dQ: np.ndarray) -> np.ndarray:
        model, integ = self.model, pin.integrate
        return np.array([integ(model, q, dq) for q, dq in zip(Q, dQ, strict=True)])


def _one_accel(plant: Plant) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """``pin.aba`` of one plant, with its friction added to the torque when it has any."""
    model, data = plant.robot.model, plant.robot.data
    if not plant.has_friction:
        return partial(pin.aba, model, data)
    visc, coul, eps, aba = plant.viscous, plant.coulomb, plant.coulomb_eps, pin.aba

    def accel(q, v, tau):
        return aba(model, data, q, v, tau + friction_torque(visc, coul, eps, v))

    return accel


class _BatchAccel:
    """Forward dynamics of B plants at once: ``(Q, V, TAU) (B, n) -> A (B, nv)``.

    Plants of one robot model share a ``pin.ModelPool`` and one ``abaInParallel`` call; plants
    whose robots differ (a payload on some runs) are stepped by one ``pin.aba`` call each.
    """

    def __init__(self, plants: Sequence[Plant], B: int, threads: int) -> None:
        first = plants[0].robot
        self.shared = all(p.robot is first for p in plants)
        self.models = [p.robot.model for p in plants]
        self.datas = [p.robot.model.createData() for p in plants]
        self.threads = threads
        if self.shared:
            self.pool = pin.ModelPool(first.model, max(B, threads))
        # Four output buffers, used in turn: an RK4 step's four accelerations are alive together.
        self.out = [np.empty((B, first.nv)) for _ in range(4)]
        self.turn = 0
        self.friction = any(p.has_friction for p in plants)
        self.visc = np.array([p.viscous for p in plants])
        self.coul = np.array([p.coulomb for p in plants])
        self.eps = np.array([[p.coulomb_eps] for p in plants])

    def __call__(self, Q: np.ndarray, V: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if self.friction:
            tau = tau + friction_torque(self.visc, self.coul, self.eps, V)
        if self.shared:
            out = self.out[self.turn]
            self.turn = (self.turn + 1) & 3
            pin.abaInParallel(self.threads, self.pool, Q.T, V.T, tau.T, out.T)
            return out
        return np.array(
            [
                pin.aba(m, d, q, v, t)
                for m, d, q, v, t in zip(self.models, self.datas, Q, V, tau, strict=True)
            ]
        )
