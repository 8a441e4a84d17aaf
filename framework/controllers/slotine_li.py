"""Slotine-Li adaptive control: the rigid-body structure known, its inertial parameters learned.

``tau = Y(q, v, v_r, a_r) theta_hat - K_D s`` and ``theta_hat' = -Gamma Y^T s``, with
``e = q_d - q``, ``v_r = v_d + Lambda e``, ``a_r = a_d + Lambda e'`` and ``s = v - v_r``
(Slotine and Li, "On the adaptive control of robot manipulators", IJRR 6(3), 1987). Here
``Lambda = K1`` and ``K_D = K2`` of the PD family, so that ``-K_D s = K2 e2`` is the same
feedback as PD's, and ``Y theta`` is ``M(q) a_r + C(q, v) v_r + g(q)``, linear in the 10
inertial parameters of each body.

The regressor comes from Pinocchio's ``computeJointTorqueRegressor(model, data, q, v, a)``,
whose velocity term is quadratic in ``v``: its polarisation gives the bilinear Coriolis term,

    Y(q, v, v_r, a_r) = Y(q, 0, a_r) + (Y(q, v + v_r, 0) - Y(q, v - v_r, 0)) / 4,

which is ``M a_r + C(q, v) v_r + g`` with the Christoffel ``C`` that makes ``M' - 2 C`` skew
(:func:`slotine_li_regressor`; a test checks it against ``pin.computeCoriolisMatrix``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..validation import as_gain, check_choice, check_flag, check_positive_scalar
from .base import (
    PDController,
    _is_auto,
    check_learning_rate,
    check_model,
    check_state_keys,
    state_array,
)

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = [
    "SlotineLi",
    "slotine_li_regressor",
    "inertial_parameters",
    "pseudo_inertias",
    "project_consistent",
]

FRICTION = (None, "viscous", "coulomb", "both")
REGRESSORS = ("auto", "measured", "desired", "mixed")


def slotine_li_regressor(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    v_r: np.ndarray,
    a_r: np.ndarray,
) -> np.ndarray:
    """``Y`` (nv, 10 nb) with ``Y theta = M(q) a_r + C(q, v) v_r + g(q)`` (armature aside).

    Three calls of ``pin.computeJointTorqueRegressor``: the polarisation of its quadratic
    velocity term gives the bilinear ``C(q, v) v_r``; the gravity terms of the two velocity
    calls cancel.

    Parameters
    ----------
    model, data : pinocchio.Model, pinocchio.Data
    q : numpy.ndarray, shape (nq,)
    v, v_r, a_r : numpy.ndarray, shape (nv,)
        Measured velocity, reference velocity and reference acceleration.

    Returns
    -------
    numpy.ndarray, shape (nv, 10 (njoints - 1))
    """
    reg, zero = pin.computeJointTorqueRegressor, np.zeros_like(v)
    Y = reg(model, data, q, zero, a_r)
    plus = reg(model, data, q, v + v_r, zero)
    minus = reg(model, data, q, v - v_r, zero)
    return Y + 0.25 * (plus - minus)


def inertial_parameters(robot: Robot) -> np.ndarray:
    """The 10 dynamic parameters of every body, ``[m, m c, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``
    (kg, kg m, kg m^2; the inertia about the joint frame's origin), in joint order."""
    m = robot.model
    return np.concatenate([m.inertias[i].toDynamicParameters() for i in range(1, m.njoints)])


def _pseudo_inertia_map() -> tuple[np.ndarray, np.ndarray]:
    """The linear map from a body's 10 parameters to its pseudo-inertia's 16 entries, and its
    left inverse: ``J.ravel() = A @ theta_b`` and ``theta_b = A_inv @ J.ravel()``.

    ``J = [[Sigma, h], [h^T, m]]`` with ``Sigma = tr(I) / 2 - I``, ``h = m c`` and ``I`` the
    inertia about the frame's origin, ``theta_b = [m, h, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``.
    """
    A = np.zeros((16, 10))
    # Entries of I by parameter index: (row, col) pairs, both triangles.
    inertia = {4: [(0, 0)], 5: [(0, 1), (1, 0)], 6: [(1, 1)], 7: [(0, 2), (2, 0)],
               8: [(1, 2), (2, 1)], 9: [(2, 2)]}  # fmt: skip
    for k, cells in inertia.items():
        for r, c in cells:
            A[4 * r + c, k] -= 1.0  # Sigma = -I ...
        if len(cells) == 1:  # ... + tr(I) / 2 on the diagonal
            for d in range(3):
                A[5 * d, k] += 0.5
    for i in range(3):
        A[4 * i + 3, 1 + i] = A[12 + i, 1 + i] = 1.0  # h, both sides
    A[15, 0] = 1.0  # m
    return A, np.linalg.pinv(A)


_J_MAP, _J_INV = _pseudo_inertia_map()


def pseudo_inertias(theta: np.ndarray) -> np.ndarray:
    """The 4x4 pseudo-inertia ``J = [[Sigma, h], [h^T, m]]`` of each body, (nb, 4, 4).

    ``Sigma = tr(I) / 2 - I`` with ``I`` the inertia about the frame's origin and ``h = m c``.
    A body's parameters are physically consistent (a mass distribution exists) iff its ``J`` is
    positive semi-definite (Wensing, Kim and Slotine, RA-L 2018). ``J`` is linear in the
    parameters: one product gives every body's.
    """
    p = np.asarray(theta, dtype=float).reshape(-1, 10)
    return (p @ _J_MAP.T).reshape(-1, 4, 4)


def _parameters_of(J: np.ndarray) -> np.ndarray:
    """The inverse of :func:`pseudo_inertias`: (nb, 4, 4) -> (10 nb,)."""
    return (J.reshape(-1, 16) @ _J_INV.T).ravel()


def project_consistent(
    theta: np.ndarray, floor: np.ndarray, ceiling: np.ndarray | None = None
) -> np.ndarray:
    """The nearest parameters (Frobenius norm of ``J``) whose pseudo-inertias are ``>= floor``
    and whose traces are ``<= ceiling``.

    Each body's ``J`` keeps its eigenvectors; its eigenvalues are raised to at least that
    body's ``floor`` (nb,): a positive mass and a positive-definite inertia about the centre of
    mass, with the triangle inequality of the principal moments. With ``ceiling`` (nb,), a body
    whose eigenvalues then sum to more than its ceiling has them lowered by one common shift
    (never below the floor) until they sum to it: the Euclidean projection of the eigenvalues
    onto that set, so that ``J`` stays in a bounded set.
    """
    J = pseudo_inertias(theta)
    w, V = np.linalg.eigh(J)
    lo = floor[:, None]
    w = np.maximum(w, lo)
    if ceiling is not None:
        over = w.sum(axis=1) > ceiling
        if over.any():
            # sum(max(w - mu, lo)) is piecewise linear and decreasing in mu: bisect for mu.
            wo, lo_o, top = w[over], lo[over], ceiling[over][:, None]
            a, b = np.zeros_like(top), wo.max(axis=1, keepdims=True)
            for _ in range(60):
                mu = 0.5 * (a + b)
                big = np.maximum(wo - mu, lo_o).sum(axis=1, keepdims=True) > top
                a, b = np.where(big, mu, a), np.where(big, b, mu)
            w[over] = np.maximum(wo - b, lo_o)
    return _parameters_of(np.einsum("bij,bj,bkj->bik", V, w, V))


class SlotineLi(PDController):
    """Slotine-Li adaptive control of every inertial parameter (and optionally friction).

    Parameters
    ----------
    K1, K2 : see :class:`~rbfnn.controllers.base.PDController`
        ``Lambda`` and ``K_D``; their ``"auto"`` rules are PD's (:func:`rbfnn.defaults.
        default_gains`), so that the feedback ``-K_D s = K2 e2`` is the same.
    gamma : float, array_like of shape (P,), or "auto"
        Adaptation gain ``Gamma`` (diagonal), one per parameter. ``"auto"``: from how the
        reference excites each parameter, see :func:`rbfnn.defaults.default_adaptation`.
    gamma_rate : float, optional
        With ``gamma="auto"``: the rate of the fastest parameter mode, 1/s (default 2).
    model : Robot, optional
        The model whose parameters ``theta_hat`` starts from (and whose kinematics and armature
        the regressor uses). Default: the robot the controller is set up for.
    friction : {None, "viscous", "coulomb", "both"}
        Add columns per joint for viscous friction ``F_v v_r`` and Coulomb friction
        ``F_c tanh(v_r / coulomb_eps)``, their coefficients adapted from 0 and kept >= 0.
    coulomb_eps : float
        Velocity scale of the Coulomb column's smoothing, rad/s.
    bound : float or None
        Keep the estimate within a bounded set around where it started, by projection in the
        law's own metric ``Gamma^-1`` (so that the projection never increases the Lyapunov
        function's parameter term, as the law's stability argument needs). Each body's 10
        parameters stay in the ellipsoid ``sum_j (theta_j - theta0_j)^2 / Gamma_j <= bound^2
        sum_j theta0_j^2 / Gamma_j`` (the deviation scaled back radially when it leaves it),
        and each friction coefficient in ``[0, bound * max_t |tau_i| / max_t |v_di|]``. Without
        a bound, what the model cannot represent (friction without its columns) makes the
        estimates drift until the run diverges (seen on Panda with 0.5 N m s/rad of viscous
        friction). 10 leaves room for a payload five times the last body's mass. None: no
        bound.
    consistent : bool
        Also keep every body physically consistent: after each update a body whose
        pseudo-inertia ``J`` falls below a floor (a thousandth of the URDF body's smallest
        eigenvalue) gets the nearest ``J`` above it. Off by default, and why: that nearest ``J``
        is in the Frobenius norm of ``J``, not in ``Gamma^-1``; on a link that the reference
        barely excites, the law and the projection then pull against each other at every tick
        (on Panda with a payload and viscous friction columns, MATE 0.134 rad with it against
        7.3e-4 without). The bounded ellipsoid keeps the drift bounded either way, and a
        consistent estimate is what an identification, not a tracking task, needs.
    normalize : float or None
        Normalise the law where the regressor carries more than ``normalize`` times its energy
        along the reference, ``tr(K_D^-1/2 Y Gamma Y^T K_D^-1/2)``: the update is scaled down to
        that cap, the normalised gradient law (Ioannou and Sun, *Robust Adaptive Control*, 1996)
        above it, the plain law below. Far from the reference (the paper's start at rest, a
        1 rad error) the plain law's per-tick change grows with the square of the speeds and
        makes the sampled loop diverge within a fifth of a second at 100 Hz. None: the plain
        law everywhere.
    guard : bool
        Let the learning guard act where a joint's measured error rises above its best period
        (:mod:`rbfnn.controllers.guard`). Where its check of the loop's response finds a
        rotor inertia beyond the model's and retunes the gains to it, that rotor also goes
        into the torque's armature term (``armature * a_r``): the law adapts the links'
        parameters, and a link's inertia about a joint's axis is not that joint's alone (on
        SO-101 under ``--profile industrial``, 5.6e-3 rad without it, 1.6e-3 with it).
    regressor : {"auto", "measured", "desired", "mixed"}
        ``"measured"``: Slotine and Li's ``Y(q, v, v_r, a_r)`` of the measured state, in the
        torque and in the law. ``"desired"``: the desired compensation of Sadegh and Horowitz
        ("Stability and robustness analysis of a class of adaptive controllers for robotic
        manipulators", IJRR 9(3), 1990), ``Y_d = Y(q_d, v_d, v_d, a_d)`` of the reference
        alone, in both, without their nonlinear term (the feedback gains of the PD family keep
        the loop stable near the reference). ``"mixed"``: ``Y`` of the measured state in the
        torque, ``Y_d`` in the law. On a velocity differenced from encoder counts the
        measured law drifts: the noise ``n`` of ``v`` enters ``a_r`` (through ``Lambda e'``)
        and ``s`` alike, so that ``Y^T s`` holds ``-Lambda n^2`` on each joint's inertia,
        whose mean raises the inertias until the loop goes unstable (Baxter's wrist under
        ``--profile industrial``: 60 times its inertia in 12 s). ``Y_d`` holds no noise, and
        the law's mean is that of the tracking error alone. The measured torque keeps the
        model's ``M(q) Lambda e'``, a derivative feedback shaped by the arm's inertia, which
        ``"desired"`` drops; with the law on ``Y_d`` the Lyapunov function's derivative holds
        ``s^T (Y - Y_d) theta_tilde``, of the order of the tracking error, as in Sadegh and
        Horowitz's own analysis. ``"auto"`` (the default): ``"mixed"`` where the loop the
        controller is set up for reads a velocity other than the plant's own
        (``lag_.velocity`` is ``"diff"``, or ``"sensor"`` in a loop with a delay; a loop with
        neither gives no ``lag_``), ``"measured"`` otherwise.

    Attributes
    ----------
    theta_ : numpy.ndarray, shape (P,)
        The estimate: 10 per body (see :func:`inertial_parameters`), then the friction
        coefficients.
    theta0_ : numpy.ndarray, shape (P,)
        Where it started.
    gamma_ : numpy.ndarray, shape (P,)
    bounded_, projected_ : int
        Ticks at which the bound, and the consistency projection, acted.
    regressor_ : str
        ``"measured"``, ``"desired"`` or ``"mixed"``: the regressor in use.
    """

    name = "slotine-li"
    learns = True
    _resolved = (*PDController._resolved, "gamma_")

    def __init__(
        self,
        K1: Any = "auto",
        K2: Any = "auto",
        *,
        gamma: Any = "auto",
        gamma_rate: float | None = None,
        model: Robot | None = None,
        friction: str | None = None,
        coulomb_eps: float = 1e-2,
        bound: float | None = 10.0,
        consistent: bool = False,
        normalize: float | None = 10.0,
        guard: bool = True,
        regressor: str = "auto",
    ) -> None:
        super().__init__(K1, K2)
        owner = "SlotineLi"
        self.regressor = check_choice(regressor, "regressor", owner, REGRESSORS)
        self.guard = check_flag(guard, "guard", owner)
        self.gamma, self.gamma_rate = check_learning_rate(gamma, gamma_rate, owner)
        self.model = check_model(model, owner)
        self.friction = check_choice(friction, "friction", owner, FRICTION) if friction else None
        self.coulomb_eps = check_positive_scalar(coulomb_eps, "coulomb_eps", owner)
        if not isinstance(consistent, (bool, np.bool_)):
            raise ParameterError(
                f"The 'consistent' parameter of SlotineLi must be true or false. Got "
                f"{consistent!r} instead."
            )
        self.consistent = bool(consistent)
        self.bound = None if bound is None else check_positive_scalar(bound, "bound", owner)
        self.normalize = (
            None if normalize is None else check_positive_scalar(normalize, "normalize", owner)
        )

    def _setup(self, robot, trajectory, dt):
        super()._setup(robot, trajectory, dt)
        from ..defaults import adaptation_excitation, default_adaptation

        nominal = self.model if self.model is not None else robot
        if (nominal.nq, nominal.nv) != (robot.nq, robot.nv):
            raise ParameterError(
                "The 'model' parameter of SlotineLi must have the robot's dimensions "
                f"(nq={robot.nq}, nv={robot.nv}). Got nq={nominal.nq}, nv={nominal.nv} instead."
            )
        self._model, self._data = nominal.model, nominal.model.createData()
        self._armature0 = np.asarray(nominal.model.armature, dtype=float).copy()
        self._armature = self._armature0.copy()
        nv = robot.nv
        measured_velocity = self.lag_ is None or self.lag_.velocity == "true"
        if self.regressor == "auto":
            self.regressor_ = "measured" if measured_velocity else "mixed"
        else:
            self.regressor_ = self.regressor
        self._desired = self.regressor_ == "desired"
        self._mixed = self.regressor_ == "mixed"
        self._viscous = self.friction in ("viscous", "both")
        self._coulomb = self.friction in ("coulomb", "both")
        body = inertial_parameters(nominal)
        self.n_body_ = nb = len(body)
        extra = nv * (int(self._viscous) + int(self._coulomb))
        self.theta0_ = np.concatenate([body, np.zeros(extra)])
        J0 = pseudo_inertias(body)
        trace0 = np.trace(J0, axis1=1, axis2=2)
        # At most a thousandth of the URDF body's own smallest eigenvalue, so that a URDF body
        # near the boundary (a thin link) is not pushed back to the floor at every tick; 0 for a
        # URDF body that is itself inconsistent (its first projection makes it consistent).
        self._floor = np.clip(np.linalg.eigvalsh(J0)[:, 0] * 1e-3, 0.0, 1e-6 * trace0)
        self._floor_J = self._floor[:, None, None] * np.eye(4)
        A = adaptation_excitation(self, trajectory)
        if _is_auto(self.gamma):
            rule = {} if self.gamma_rate is None else {"rate": self.gamma_rate}
            self.gamma_ = default_adaptation(A, **rule)
        else:
            self.gamma_ = as_gain(self.gamma, "gamma", "SlotineLi", len(self.theta0_))
        self._gdt = self.gamma_ * dt
        self._inv_k2 = 1.0 / self.K2_
        if self.bound is not None:
            from rbfnn.trajectories.sampling import reference_torques, sample_period

            g_body = self.gamma_[:nb].reshape(-1, 10)
            self._radius2 = self.bound**2 * (body.reshape(-1, 10) ** 2 / g_body).sum(axis=1)
            tau = np.abs(reference_torques(nominal, trajectory, 64)).max(axis=0)
            speed = np.abs(sample_period(trajectory, 64)[1]).max(axis=0)
            fmax = self.bound * tau / np.maximum(speed, 1e-6)
            self._fmax = np.tile(fmax, int(self._viscous) + int(self._coulomb))
        # The law's gain tr(K_D^-1/2 Y Gamma Y^T K_D^-1/2) along the reference.
        self._energy_cap = (
            None if self.normalize is None else self.normalize * float(self.gamma_ @ np.diag(A))
        )

    def _retuned(self, old_K2, model, plan):
        from ..defaults import adaptation_excitation

        # The rotor inertia the loop's response showed beyond the arm's model (the learning
        # guard's check) goes into the torque's armature term: the law adapts the links'
        # parameters, whose inertia about a joint's axis is not that joint's alone.
        extra = np.asarray(model.model.armature, dtype=float) - np.asarray(
            self.robot_.model.armature, dtype=float
        )
        self._armature = self._armature0 + np.maximum(extra, 0.0)
        self._inv_k2 = 1.0 / self.K2_
        if self.normalize is not None:  # the cap of the law's gain under the new K_D
            A = adaptation_excitation(self, self.trajectory_)
            self._energy_cap = self.normalize * float(self.gamma_ @ np.diag(A))

    def regressor_of(self, q, v, v_r, a_r) -> np.ndarray:
        """``Y`` (nv, P) of this controller: the bodies' columns, then the friction columns."""
        return self._with_friction(
            slotine_li_regressor(self._model, self._data, q, v, v_r, a_r), v_r
        )

    def desired_regressor(self, q_d, v_d, a_d) -> np.ndarray:
        """``Y_d = Y(q_d, v_d, v_d, a_d)`` (nv, P), the desired compensation's regressor: with
        ``v = v_r`` the bilinear Coriolis term is the quadratic one, one call of
        ``pin.computeJointTorqueRegressor``."""
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q_d, v_d, a_d)
        return self._with_friction(Y, v_d)

    def _with_friction(self, Y: np.ndarray, v_r: np.ndarray) -> np.ndarray:
        cols = [Y]
        if self._viscous:
            cols.append(np.diag(v_r))
        if self._coulomb:
            cols.append(np.diag(np.tanh(v_r / self.coulomb_eps)))
        return np.hstack(cols) if len(cols) > 1 else Y

    def reset(self) -> None:
        self.theta_ = self.theta0_.copy()
        self.projected_ = 0
        self.bounded_ = 0

    def features(self, t, q_d, v_d, a_d):
        """``[v_d, a_d]`` of each tick, (K, 2 nv); where the law or the torque uses the desired
        compensation, the reference's configuration first, ``[q_d (nq), v_d, a_d]``."""
        if not (self._desired or self._mixed):
            return np.concatenate((v_d, a_d), axis=1)
        return np.concatenate((self.robot_.configuration(q_d), v_d, a_d), axis=1)

    def step(self, e, de, q, v, feat):
        nv = len(e)
        K1 = self.K1_
        e2 = de + K1 * e  # = -s
        nq = len(feat) - 2 * nv  # 0 where the features hold no configuration (features)
        v_d, a_d = feat[nq : nq + nv], feat[nq + nv :]
        if self._desired:
            Y = self.desired_regressor(feat[:nq], v_d, a_d)
            ff = Y.dot(self.theta_) + self._armature * a_d
        else:
            v_r = v_d + K1 * e
            a_r = a_d + K1 * de
            Y = self.regressor_of(q, v, v_r, a_r)
            ff = Y.dot(self.theta_) + self._armature * a_r
            if self._mixed:  # the law's regressor: the reference's, which holds no noise
                Y = self.desired_regressor(feat[:nq], v_d, a_d)
        # theta' = -Gamma Y^T s at the control rate, after this tick's torque; normalised where
        # the regressor's energy exceeds its cap (far from the reference, e.g. starting at rest).
        step = self._gdt * Y.T.dot(self.learning_error(e2, e, de) if self.guarded_ else e2)
        if self._energy_cap is not None:
            energy = ((Y * Y).dot(self.gamma_) * self._inv_k2).sum()
            if energy > self._energy_cap:
                step *= self._energy_cap / energy
        self.theta_ += step
        if self.bound is not None:
            self._bound()
        if self.consistent:
            self._project()
        return self.K2_ * e2, ff

    def _bound(self) -> None:
        """The projection onto the bounded set, in the law's metric ``Gamma^-1``."""
        nb = self.n_body_
        dev = (self.theta_[:nb] - self.theta0_[:nb]).reshape(-1, 10)
        size2 = (dev * dev / self.gamma_[:nb].reshape(-1, 10)).sum(axis=1)
        out = size2 > self._radius2
        if out.any():
            scale = np.where(out, np.sqrt(self._radius2 / np.maximum(size2, 1e-300)), 1.0)
            self.theta_[:nb] = (self.theta0_[:nb].reshape(-1, 10) + dev * scale[:, None]).ravel()
            self.bounded_ += 1
        if nb < len(self.theta_):
            np.clip(self.theta_[nb:], 0.0, self._fmax, out=self.theta_[nb:])

    def _project(self) -> None:
        """The projection of each body onto the physically consistent set (``consistent``)."""
        nb = self.n_body_
        body = self.theta_[:nb]
        if not np.isfinite(body).all():
            return  # a run that diverged: the simulation stops it
        try:  # the usual case, one batched factorisation: every J is still definite enough
            np.linalg.cholesky(pseudo_inertias(body) - self._floor_J)
        except np.linalg.LinAlgError:
            # Raised to twice the floor the check uses: a margin, so that the next tick's check
            # does not fail on the rounding of a J left exactly at the floor.
            self.theta_[:nb] = project_consistent(body, 2.0 * self._floor)
            self.projected_ += 1

    def state(self) -> dict[str, np.ndarray]:
        return {"theta": self.theta_.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        check_state_keys("SlotineLi", state, ("theta",))
        if "theta" in state:
            self.theta_ = state_array("SlotineLi", "theta", state["theta"], self.theta0_.shape)

    def body_masses(self, theta: np.ndarray | None = None) -> np.ndarray:
        """Each body's mass in ``theta`` (default the current estimate), kg, (nb,)."""
        th = self.theta_ if theta is None else np.asarray(theta)
        return th[: self.n_body_ : 10].copy()
