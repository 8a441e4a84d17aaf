"""The torque of an arm as a linear function of its parameters: links, rotors and friction.

Pinocchio's joint-torque regressor ``Y_l(q, v, a)`` (``pin.computeJointTorqueRegressor``)
gives the rigid-body torque ``pin.rnea(q, v, a)`` as ``Y_l pi``, with ``pi`` ten dynamic
parameters per moving body, ``[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]``
(``pin.Inertia.toDynamicParameters``: mass, first moment, and rotational inertia about the
joint frame's origin, in the joint frame). It leaves out ``model.armature``. Three columns per
joint complete it to the torque the plant needs (:func:`rbfnn.engine.plant.friction_torque`
is the friction it overcomes):

- armature, ``q''_i``: a rotor inertia reflected to the joint, ``N^2 J_m`` (kg m^2; kg on a
  prismatic joint);
- viscous, ``q'_i`` (N m s/rad; N s/m);
- Coulomb, ``tanh(q'_i / eps)`` (N m; N), the plant's smoothed dry friction with its velocity
  scale ``eps`` (:data:`COULOMB_EPS`, ``Plant``'s default). On a real arm dry friction is a
  sign law; with ``|q'| > 5 eps`` the two agree to 1e-4, and the fit uses no sample slower
  than that (:func:`rbfnn.identification.fit`).

So ``tau = Y(q, v, a) theta`` with ``Y = [Y_l | diag(a) | diag(v) | diag(tanh(v / eps))]``
and ``theta = [pi, armature, viscous, coulomb]``: :func:`regressor` and
:func:`parameter_vector`.

Not every link parameter moves the torque: a body's mass below a joint that only turns about a
vertical axis does not, and sums of parameters act as one. The identifiable combinations, the
*base parameters*, are found the standard way (Gautier's), by QR with column pivoting of the
regressor stacked over many states (:func:`base_parameters`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..errors import ParameterError

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = [
    "COULOMB_EPS",
    "JOINT_PARAMETERS",
    "LINK_PARAMETERS",
    "joint_columns",
    "link_regressor",
    "link_torque",
    "regressor",
    "parameter_vector",
    "link_parameters",
    "parameter_names",
    "BaseParameters",
    "base_parameters",
]

#: The velocity scale of the plant's smoothed Coulomb law ``tanh(v / eps)``, rad/s (m/s): the
#: default ``coulomb_eps`` of :class:`rbfnn.Plant`.
COULOMB_EPS = 1e-2
#: The per-joint parameters, in the order of their columns.
JOINT_PARAMETERS = ("armature", "viscous", "coulomb")
#: The ten dynamic parameters of a body, in Pinocchio's order (``toDynamicParameters``).
LINK_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def _samples(robot: Robot, q, v, a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q, v, a = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, a))
    if q.shape[1] != robot.nq or v.shape[1] != robot.nv or a.shape[1] != robot.nv:
        raise ParameterError(
            f"The states of the regressor of {robot.name} must have shapes (K, {robot.nq}), "
            f"(K, {robot.nv}), (K, {robot.nv}). Got {q.shape}, {v.shape}, {a.shape} instead."
        )
    if not len(q) == len(v) == len(a):
        raise ParameterError(
            f"The states of the regressor of {robot.name} must have one row per sample. Got "
            f"{len(q)}, {len(v)} and {len(a)} rows instead."
        )
    return q, v, a


def joint_columns(v: np.ndarray, a: np.ndarray, coulomb_eps: float = COULOMB_EPS) -> np.ndarray:
    """Each joint's own columns: ``q''_i``, ``q'_i`` and ``tanh(q'_i / eps)``.

    Parameters
    ----------
    v, a : numpy.ndarray, shape (K, nv)
        Joint velocities (rad/s, m/s) and accelerations (rad/s^2, m/s^2).
    coulomb_eps : float
        The Coulomb law's velocity scale, rad/s (m/s).

    Returns
    -------
    numpy.ndarray, shape (K, nv, 3)
        ``[..., i, :]`` multiplies joint ``i``'s armature, viscous and Coulomb friction in the
        torque of joint ``i`` (and of no other joint).
    """
    v, a = np.asarray(v, dtype=float), np.asarray(a, dtype=float)
    return np.stack([a, v, np.tanh(v / coulomb_eps)], axis=-1)


def link_regressor(robot: Robot, q, v, a) -> np.ndarray:
    """Pinocchio's joint-torque regressor at each sample, shape (K, nv, 10 nb).

    ``nb = njoints - 1`` moving bodies, ten columns each (:data:`LINK_PARAMETERS`); the
    armature is not in it.
    """
    q, v, a = _samples(robot, q, v, a)
    model, data = robot.model, robot.model.createData()
    out = np.empty((len(q), robot.nv, 10 * (model.njoints - 1)))
    reg = pin.computeJointTorqueRegressor
    for k in range(len(q)):
        out[k] = reg(model, data, q[k], v[k], a[k])
    return out


def link_torque(robot: Robot, q, v, a) -> np.ndarray:
    """The links' own torque ``Y_l pi``: ``pin.rnea`` without ``model.armature``, (K, nv), N m."""
    q, v, a = _samples(robot, q, v, a)
    model = robot.model
    if np.any(model.armature):
        model = pin.Model(model)
        model.armature = np.zeros(robot.nv)
    data = model.createData()
    out = np.empty((len(q), robot.nv))
    for k in range(len(q)):
        out[k] = pin.rnea(model, data, q[k], v[k], a[k])
    return out


def regressor(
    robot: Robot, q, v, a, *, coulomb_eps: float = COULOMB_EPS, links: bool = True
) -> np.ndarray:
    """The full regressor ``Y(q, v, a)``: ``tau = Y theta`` (see the module's notes).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (K, nq)
        Configurations.
    v, a : array_like, shape (K, nv)
        Velocities and accelerations.
    coulomb_eps : float
        The Coulomb law's velocity scale, rad/s (m/s).
    links : bool
        Whether the link columns come first (False: the joint columns alone).

    Returns
    -------
    numpy.ndarray, shape (K, nv, 10 nb + 3 nv) (or (K, nv, 3 nv))
        Columns: the bodies' dynamic parameters (body by body, :data:`LINK_PARAMETERS`), then
        every joint's armature, then every joint's viscous friction, then every joint's
        Coulomb friction (:func:`parameter_names`).
    """
    q, v, a = _samples(robot, q, v, a)
    K, nv = len(q), robot.nv
    cols = joint_columns(v, a, coulomb_eps)  # (K, nv, 3)
    joint = np.zeros((K, nv, 3 * nv))
    idx = np.arange(nv)
    for j in range(3):
        joint[:, idx, j * nv + idx] = cols[:, :, j]
    if not links:
        return joint
    return np.concatenate([link_regressor(robot, q, v, a), joint], axis=2)


def link_parameters(robot: Robot) -> np.ndarray:
    """The arm's link parameters ``pi``, shape (10 nb,), from ``model.inertias``."""
    model = robot.model
    return np.concatenate(
        [np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)]
    )


def parameter_vector(robot: Robot, viscous=0.0, coulomb=0.0, *, links: bool = True) -> np.ndarray:
    """``theta`` of an arm: its link parameters, ``model.armature``, and the friction given.

    Parameters
    ----------
    robot : Robot
    viscous, coulomb : float or array_like, shape (nv,)
        N m s/rad and N m (N s/m and N on a prismatic joint).
    links : bool
        Whether the link parameters come first (as in :func:`regressor`).

    Returns
    -------
    numpy.ndarray, shape (10 nb + 3 nv,) (or (3 nv,))
    """
    nv = robot.nv
    joint = np.concatenate(
        [
            np.asarray(robot.model.armature, dtype=float),
            np.broadcast_to(np.asarray(viscous, dtype=float), (nv,)),
            np.broadcast_to(np.asarray(coulomb, dtype=float), (nv,)),
        ]
    )
    return np.concatenate([link_parameters(robot), joint]) if links else joint


def parameter_names(robot: Robot, *, links: bool = True) -> list[str]:
    """Names of the columns of :func:`regressor`: ``"<joint>.<m|mcx|...>"`` for the body a
    joint moves, then ``"<joint>.armature"``, ``"<joint>.viscous"``, ``"<joint>.coulomb"``."""
    model = robot.model
    names = [
        f"{model.names[i]}.{p}" for i in range(1, model.njoints) for p in LINK_PARAMETERS
    ] if links else []  # fmt: skip
    joints = robot.velocity_joint_names
    return names + [f"{j}.{p}" for p in JOINT_PARAMETERS for j in joints]


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations of the link parameters (the base parameters).

    Attributes
    ----------
    independent : numpy.ndarray of int, shape (r,)
        Link columns (indices into the ``10 nb`` of :func:`link_regressor`) that form the base
        set, in the order QR with column pivoting chose them.
    combination : numpy.ndarray, shape (r, 10 nb)
        ``beta = combination @ pi``: each base parameter is its column's parameter plus the
        dependent columns' parameters it stands for.
    rank : int
        ``r``, the number of base parameters.
    relative : numpy.ndarray, shape (10 nb,)
        Each pivoted column's ``|R_jj| / |R_00|`` (in pivot order), what the threshold cut.
    """

    independent: np.ndarray
    combination: np.ndarray
    rank: int
    relative: np.ndarray


def base_parameters(
    robot: Robot,
    Y: np.ndarray | None = None,
    *,
    joint: np.ndarray | None = None,
    samples: int | None = None,
    seed: int = 0,
    tol: float = 1e-8,
    armature: bool = True,
) -> BaseParameters:
    """The base parameters of the links, by QR with column pivoting (Gautier, 1990).

    Parameters
    ----------
    robot : Robot
    Y : numpy.ndarray, shape (rows, 10 nb), optional
        The link regressor stacked over the data (rows = samples x joints). Default: over
        ``samples`` seeded random states within the arm's position limits and velocities and
        accelerations of unit scale, which finds the structural base set.
    joint : numpy.ndarray, shape (rows, p_j), optional
        Columns fitted beside the links (the armature's, on the same rows). They are taken
        first: the link columns are projected off their span before the pivoting, so that a
        link parameter that acts exactly as an armature (the inertia about the axis of a first
        joint) is not a base parameter; the armature takes that value.
    samples : int, optional
        Random states when ``Y`` is not given (default ``max(200, 40 nb / nv)``).
    seed : int
        Seed of the random states.
    tol : float
        A pivoted column whose ``|R_jj|`` is below ``tol`` times the first one's is dependent.
        The columns are scaled to unit norm first, so that the choice does not depend on units.
    armature : bool
        With ``Y`` not given: take the random states' armature columns first (as ``joint``),
        so that the base set is the one fitted beside an armature per joint.

    Returns
    -------
    BaseParameters
    """
    if Y is None:
        rng = np.random.default_rng(seed)
        n = samples or max(200, 40 * (robot.model.njoints - 1) // max(robot.nv, 1))
        q = np.array([robot.random_configuration(rng) for _ in range(n)])
        v, a = rng.standard_normal((n, robot.nv)), rng.standard_normal((n, robot.nv))
        Y = link_regressor(robot, q, v, a).reshape(-1, 10 * (robot.model.njoints - 1))
        if armature:
            joint = regressor(robot, q, v, a, links=False)[:, :, : robot.nv].reshape(-1, robot.nv)
    Y = np.asarray(Y, dtype=float)
    if joint is not None and joint.size:
        Q, _ = np.linalg.qr(joint)
        Y = Y - Q @ (Q.T @ Y)
    norms = np.linalg.norm(Y, axis=0)
    # A column of rounding noise (a parameter that does not act) is a zero column, not one
    # to scale up to unit norm.
    zero = norms <= 1e-10 * max(float(norms.max(initial=0.0)), 1e-300)
    Y = np.where(zero[None, :], 0.0, Y)
    scale = np.where(zero, 1.0, norms)
    _, R, piv = scipy.linalg.qr(Y / scale, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    top = diag[0] if diag.size and diag[0] > 0 else 1.0
    relative = np.zeros(Y.shape[1])
    relative[: diag.size] = diag / top
    r = int(np.sum(relative > tol))
    ind, dep = piv[:r], piv[r:]
    # Y_dep = Y_ind K (in the scaled columns): beta = pi_ind + K pi_dep, scales restored.
    R1, R2 = R[:r, :r], R[:r, r:]
    K = scipy.linalg.solve_triangular(R1, R2) if dep.size else np.zeros((r, 0))
    K = K * scale[dep][None, :] / scale[ind][:, None]
    comb = np.zeros((r, Y.shape[1]))
    comb[np.arange(r), ind] = 1.0
    comb[:, dep] = K
    return BaseParameters(ind, comb, r, relative)
