"""A reference made to identify an arm: a periodic Fourier series whose regressor is well
conditioned, within the arm's limits.

The field's practice (Swevers et al., 1997) is a finite Fourier series optimized for the
condition number of the regressor along it. :func:`excitation_reference` draws seeded
candidates with :meth:`rbfnn.trajectories.FourierTrajectory.random` (each scaled into the
position, velocity, acceleration and effort limits with a margin, centred where the inertia is
well conditioned) and keeps the one whose regressor, sampled over a period, has the smallest
condition number (:func:`excitation_condition`): the joint columns alone with the links held,
and the links' base columns beside them with ``links=True``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..controllers.base import PDController, check_state_keys
from ..controllers.law import pd_feedback
from ..errors import ParameterError
from ..parallel import one_blas_thread
from ..validation import as_gain, check_flag, check_positive_scalar
from .regressor import COULOMB_EPS, base_parameters, joint_columns, link_regressor

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import FourierTrajectory, PeriodicTrajectory

__all__ = [
    "EXCITATION_PERIOD",
    "EXCITATION_HARMONICS",
    "EXCITATION_DURATION",
    "excitation_reference",
    "excitation_condition",
    "ExcitationPD",
]

#: The excitation's period, s: long enough for a slow arm (Kinova's joints: 0.63 rad/s) to
#: sweep its range, short enough for six periods in a minute.
EXCITATION_PERIOD = 10.0
#: Its harmonics (the highest at 0.5 Hz, twenty times below the fit's filter).
EXCITATION_HARMONICS = 5
#: Seconds of arm time the excitation runs by default: six periods.
EXCITATION_DURATION = 60.0


def excitation_condition(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    *,
    links: bool = False,
    coulomb_eps: float = COULOMB_EPS,
    samples: int = 400,
) -> float:
    """The condition number of the regressor along one period of ``trajectory``.

    Parameters
    ----------
    robot : Robot
    trajectory : PeriodicTrajectory
    links : bool
        Include the links' base columns (:func:`~.regressor.base_parameters`) beside the
        joint columns.
    coulomb_eps : float
        The Coulomb law's velocity scale, rad/s.
    samples : int
        Samples over the period.

    Returns
    -------
    float
        ``sigma_max / sigma_min`` of the regressor with its columns scaled to unit norm, over
        the samples the fit would use (each joint's, away from rest; see
        :func:`rbfnn.identification.fit`). With the links held the joints' blocks are apart,
        and it is the largest singular value of any over the smallest of any. ``inf`` when a
        column is empty.
    """
    from rbfnn.trajectories.sampling import sample_period

    from .fit import V_SLOW

    x, v, a = sample_period(trajectory, samples)
    moving = np.abs(v) >= V_SLOW * coulomb_eps  # (K, nv)
    cols = joint_columns(v, a, coulomb_eps)  # (K, nv, 3)
    if not links:
        sv = []
        for i in range(robot.nv):
            A = cols[moving[:, i], i]
            if len(A) < 3:
                return math.inf
            sv.append(_unit_singular(A))
        s = np.concatenate(sv)
        return float(s.max() / s.min()) if s.min() > 0 else math.inf
    q = robot.configuration(x)
    Y = link_regressor(robot, q, v, a)  # (K, nv, P)
    ks, js = np.nonzero(moving)
    J = np.zeros((len(ks), 3 * robot.nv))
    for p in range(3):
        J[np.arange(len(ks)), p * robot.nv + js] = cols[ks, js, p]
    Yl = Y[ks, js]
    base = base_parameters(robot)
    M = np.hstack([Yl[:, base.independent], J])
    s = _unit_singular(M)
    return float(s.max() / s.min()) if s.min() > 0 else math.inf


def _unit_singular(A: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(A, axis=0)
    if np.any(norms == 0):
        return np.zeros(A.shape[1])
    return np.linalg.svd(A / norms, compute_uv=False)


@one_blas_thread  # small matrices: BLAS threads only spin
def excitation_reference(
    robot: Robot,
    *,
    period: float = EXCITATION_PERIOD,
    harmonics: int = EXCITATION_HARMONICS,
    seed: int = 0,
    candidates: int = 16,
    links: bool = False,
    margin: float = 0.1,
    amplitude: float = 1.0,
    coulomb_eps: float = COULOMB_EPS,
) -> FourierTrajectory:
    """The best conditioned of ``candidates`` seeded Fourier series within the arm's limits.

    Parameters
    ----------
    robot : Robot
        The arm as the controllers know it (its limits and inertia).
    period : float
        s (:data:`EXCITATION_PERIOD`).
    harmonics : int
        (:data:`EXCITATION_HARMONICS`).
    seed : int
        Candidate ``k`` is :meth:`~rbfnn.trajectories.FourierTrajectory.random`'s series of seed
        ``candidates * seed + k``.
    candidates : int
        How many series are compared.
    links : bool
        Condition the links' base columns too (:func:`excitation_condition`).
    margin : float
        Fraction of each limit kept free (the tracking error of the run comes on top).
    amplitude : float
        Largest excursion of a joint from the series' centre, rad (m).
    coulomb_eps : float
        The Coulomb law's velocity scale, rad/s.

    Returns
    -------
    rbfnn.trajectories.FourierTrajectory
        Started at the phase where its joints move slowest (each relative to its top speed).

    Raises
    ------
    rbfnn.errors.ParameterError
        A bad ``candidates`` or ``seed`` (the others as ``FourierTrajectory.random`` checks
        them).
    """
    from rbfnn.trajectories import FourierTrajectory

    from ..validation import check_int

    check_int(candidates, "candidates", "excitation_reference")
    check_int(seed, "seed", "excitation_reference", minimum=0)
    best, best_c = None, math.inf
    for k in range(candidates):
        traj = FourierTrajectory.random(
            robot,
            period=period,
            harmonics=harmonics,
            seed=candidates * seed + k,
            margin=margin,
            max_amplitude=amplitude,
        )
        c = excitation_condition(robot, traj, links=links, coulomb_eps=coulomb_eps)
        if c < best_c or best is None:
            best, best_c = traj, c
    if not math.isfinite(best_c):
        raise ParameterError(
            f"No excitation of {robot.name} among {candidates} candidates moves every joint "
            "both ways; the arm's limits leave a joint no room (check its position, velocity "
            "and effort limits)."
        )
    return _slowest_start(best)


def _slowest_start(traj: FourierTrajectory, samples: int = 2000) -> FourierTrajectory:
    """``traj`` started where its fastest joint (relative to its own top speed) is slowest, so
    that a run can switch between it and a version scaled about its start
    (``scaled(s, about="start")``) with the least jump in velocity."""
    t = np.linspace(0.0, traj.period, samples, endpoint=False)
    _, v, _ = traj.evaluate(t)
    top = np.abs(v).max(axis=0)
    speed = (np.abs(v) / np.where(top > 0, top, 1.0)).max(axis=1)
    return traj.shifted(float(t[int(np.argmin(speed))]))


class ExcitationPD(PDController):
    """PD with the default gains and the model's gravity, and a breakaway push where a joint
    sticks.

    ``tau = K2 e2 + G(q_d) + c_i sign(q'_d,i)``: the PD family's feedback with the gains of
    :func:`rbfnn.defaults.default_gains` on the model it is set up with, the model's gravity at
    the desired configuration (as an identification run on hardware holds the arm up; the
    links are the URDF's, so their gravity is known, and a rotor does not change it), plus, per
    joint, a push ``c_i`` in the direction the reference moves. Without the gravity, the
    feedback's stiffness alone holds the links: a light hobby link whose gains the model's
    rotor-less inertia keeps small sags by radians (the desktop servo arm's third joint, 2.5
    rad under the hobby profile's loop). ``c_i`` starts at 0 and rises at
    ``breakaway`` N m/s while joint ``i`` sticks: its measured speed has stayed below ``v_slow``
    for ``stick`` s while the reference's is above it. Once the joint moves it holds. This is a
    breakaway test run inside the excitation: the default gains scale with the model's inertia,
    and where the model lacks a rotor and the joint has dry friction (Kinova's wrist behind the
    industrial loop: the URDF's 7.5e-4 kg m^2 gives ``K2`` = 0.037 N m s/rad and ``K1 K2`` =
    0.17 N m/rad against 1 N m), no error the reference can make drives it past the friction.
    The gravity and the push are feedforward, so they leave the loop's stability as the gains
    make it. The torque they add is part of the command (``tau_ff``), which is what the fit
    uses.

    Parameters
    ----------
    K1, K2 : see :class:`rbfnn.controllers.PDController`
    breakaway : float or array_like, shape (nv,), optional
        N m/s (N/s); default each joint's effort limit per 10 s (where the URDF has none,
        ``K1 K2`` times 1 rad per second).
    v_slow : float
        rad/s (m/s).
    stick : float
        s.
    gravity : bool
        Add the model's gravity at the desired configuration.
    """

    name = "excitation-pd"
    _resolved = (*PDController._resolved, "push_")

    def __init__(
        self,
        K1: Any = "auto",
        K2: Any = "auto",
        *,
        breakaway: Any = None,
        v_slow: float = 0.05,
        stick: float = 0.5,
        gravity: bool = True,
    ) -> None:
        super().__init__(K1, K2)
        self.gravity = check_flag(gravity, "gravity", "ExcitationPD")
        if breakaway is not None:
            as_gain(breakaway, "breakaway", "ExcitationPD")
        self.breakaway = breakaway
        self.v_slow = check_positive_scalar(v_slow, "v_slow", "ExcitationPD")
        self.stick = check_positive_scalar(stick, "stick", "ExcitationPD")

    def _setup(self, robot, trajectory, dt):
        super()._setup(robot, trajectory, dt)
        if self.breakaway is None:
            effort = robot.effort_limit
            self.rate_ = np.where(np.isfinite(effort), effort / 10.0, self.K1_ * self.K2_)
        else:
            self.rate_ = as_gain(self.breakaway, "breakaway", "ExcitationPD", robot.nv)
        self.ticks_ = max(1, int(round(self.stick / dt)))

    def reset(self) -> None:
        nv = self.robot_.nv
        self.push_ = np.zeros(nv)
        self.still_ = np.zeros(nv, dtype=int)

    def features(self, t, q_d, v_d, a_d):
        v_d = np.asarray(v_d, dtype=float)
        robot = self.robot_
        if not self.gravity:
            return np.hstack([v_d, np.zeros_like(v_d)])
        g = np.array([robot.gravity(c) for c in robot.configuration(np.asarray(q_d))])
        return np.hstack([v_d, g.reshape(v_d.shape)])

    def step(self, e, de, q, v, feat):
        _, fb = pd_feedback(e, de, self.K1_, self.K2_)
        nv = len(fb)
        feat, gravity = feat[:nv], feat[nv:]
        moving_ref = np.abs(feat) > self.v_slow
        still = (np.abs(v) < self.v_slow) & moving_ref
        self.still_ = np.where(still, self.still_ + 1, 0)
        self.push_ = self.push_ + np.where(self.still_ > self.ticks_, self.rate_ * self.dt_, 0.0)
        return fb, gravity + self.push_ * np.sign(feat) * moving_ref

    def state(self) -> dict[str, np.ndarray]:
        return {"push": self.push_.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        check_state_keys("ExcitationPD", state, ("push",))
        if "push" in state:
            self.push_ = np.asarray(state["push"], dtype=float).copy()
