"""Rotor inertia told apart from a payload: the joints' columns beside the tool body's.

With the links held at the URDF's values (:func:`rbfnn.identification.fit`), a payload's
torque has nowhere to go but the armatures: its inertia about each joint, and its coupling
into the other joints' torques, come out as rotor inertia, many times the payload's own on
an elbow. :func:`fit_payload` fits, in one least-squares problem over every joint's rows,

- each joint's armature, viscous and Coulomb friction (non-negative; those the links-held fit
  found not excited keep their prior), and
- the change of the ten dynamic parameters (:data:`~.regressor.LINK_PARAMETERS`) of the body
  that carries the tool (:func:`rbfnn.robots.tool_frame`): a payload is a change of them,
  and Pinocchio's joint-torque regressor (``pin.computeJointTorqueRegressor``) gives their
  columns in every joint's torque.

A rotor is a constant on its own joint's acceleration; a payload's torque follows the
configuration and reaches every joint the tool body hangs from. The two are told apart by
that, and the fit needs no prior on the payload beyond a ridge that only fixes the
combinations the data do not excite: :data:`RIDGE` times the mean squared column norm, which
leaves a 1 kg payload whole on a 1 s window (a ridge of ``1e-6`` already shrinks it).

Rows are weighted by one over each joint's torque RMS, so that a wrist's torques count as
much as a shoulder's. Samples are kept as the links-held fit keeps them (slow samples of a
joint are not used for it). The armatures' standard deviations are the sandwich of
:func:`~.fit.hac_covariance`, its scores summed over each sample's joints and Bartlett-summed
over time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..parallel import one_blas_thread
from .fit import _bartlett, _by_sample, _kept_rows, _lag, _rms
from .regressor import joint_columns, link_torque

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from .data import IdentificationData
    from .model import Identification

__all__ = ["PayloadFit", "fit_payload", "RIDGE"]

#: The ridge on the tool body's parameters, relative to the mean squared column norm.
RIDGE = 1e-9


@dataclass(frozen=True)
class PayloadFit:
    """The joints' parameters with the tool body's fitted beside them.

    Attributes
    ----------
    armature, armature_std : numpy.ndarray, shape (nv,)
        Each joint's rotor inertia and its standard deviation, kg m^2 (kg).
    viscous, coulomb : numpy.ndarray, shape (nv,)
        N m s/rad (N s/m) and N m (N).
    body : int
        The tool body's joint index in the Pinocchio model.
    delta, delta_std : numpy.ndarray, shape (10,)
        The change of that body's dynamic parameters (Pinocchio's order) and its standard
        deviation, SI units.
    joint, joint_std : numpy.ndarray, shape (nv,)
        Each joint's inertia beyond the URDF's links at the data's peak, kg m^2 (kg): its
        armature plus what the tool body's change adds to ``max_t M_ii`` over the data's
        configurations; what the links-held fit calls the joint's armature when it is right.
        A wrist's rotor that the fit splits between its armature and the tool body's
        inertia about that axis (nearly one column) comes back whole here.
    residual : numpy.ndarray, shape (nv,)
        Each joint's RMS torque residual over its kept rows, N m (N).
    """

    armature: np.ndarray
    armature_std: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    body: int
    delta: np.ndarray
    delta_std: np.ndarray
    joint: np.ndarray
    joint_std: np.ndarray
    residual: np.ndarray

    @property
    def mass(self) -> float:
        """The tool body's change of mass, kg."""
        return float(self.delta[0])

    @property
    def mass_std(self) -> float:
        """Its standard deviation, kg."""
        return float(self.delta_std[0])


def tool_body(robot: Robot) -> int:
    """The Pinocchio joint index of the body that carries the tool frame."""
    from rbfnn.robots import tool_frame
    from rbfnn.robots.payload import frame_id

    return int(robot.model.frames[frame_id(robot, tool_frame(robot))].parentJoint)


@one_blas_thread
def fit_payload(
    robot: Robot, data: IdentificationData, held: Identification, *, ridge: float = RIDGE
) -> PayloadFit:
    """Fit the joints' armature and friction with the tool body's parameters (module notes).

    Parameters
    ----------
    robot : Robot
        The controller's model (the URDF's links, ``model.armature`` the armature's prior).
    data : IdentificationData
    held : Identification
        The links-held fit of the same data (:func:`~.fit.fit`): which parameters are excited.
    ridge : float
        The ridge on the tool body's parameters, relative to the mean squared column norm.

    Returns
    -------
    PayloadFit
    """
    nv = robot.nv
    eps = held.coulomb_eps
    keep = _kept_rows(data, eps)
    body = tool_body(robot)
    model = robot.model
    mdata = model.createData()
    K = len(data)
    Yb = np.empty((K, nv, 10))
    cols_b = slice(10 * (body - 1), 10 * body)
    for k in range(K):
        Y = pin.computeJointTorqueRegressor(model, mdata, data.q[k], data.v[k], data.a[k])
        Yb[k] = Y[:, cols_b]
    y = data.tau - link_torque(robot, data.q, data.v, data.a)
    cols = joint_columns(data.v, data.a, eps)
    priors = np.stack([np.asarray(model.armature, float), np.zeros(nv), np.zeros(nv)], axis=1)
    excited = np.stack([held.excited[p] for p in ("armature", "viscous", "coulomb")], axis=1)
    free = [(i, j) for i in range(nv) for j in range(3) if excited[i, j]]
    fixed = np.where(excited, 0.0, priors)
    ks, js = np.nonzero(keep)
    w = 1.0 / np.maximum(np.sqrt(np.mean(y**2, axis=0)), 1e-9)
    Aj = np.zeros((len(ks), len(free)))
    for c, (i, j) in enumerate(free):
        on = js == i
        Aj[on, c] = cols[ks[on], i, j]
    A = np.hstack([Aj, Yb[ks, js]]) * w[js, None]
    b = (y[ks, js] - np.einsum("rp,rp->r", cols[ks, js], fixed[js])) * w[js]
    nf = len(free)
    lam = ridge * float(np.sum(A**2)) / max(A.shape[1], 1)
    x = _solve(A, b, nf, lam)
    theta = fixed + 0.0
    for c, (i, j) in enumerate(free):
        theta[i, j] = x[c]
    # The sandwich: scores summed over each sample's rows, Bartlett-summed over time.
    r = A @ x - b
    A3, R3 = _by_sample(A, r, ks, K)
    g = np.einsum("kjp,kj->kp", A3, R3)
    S = _bartlett(g, data.segment, _lag(data))
    H = A.T @ A
    H[nf:, nf:] += lam * np.eye(10)
    try:
        B = np.linalg.inv(H)
        cov = B @ S @ B
    except np.linalg.LinAlgError:
        cov = np.full(H.shape, np.nan)
    std = np.full(nv, np.nan)
    for c, (i, j) in enumerate(free):
        if j == 0:
            std[i] = math.sqrt(max(cov[c, c], 0.0))
    delta_std = np.sqrt(np.clip(np.diag(cov)[nf:], 0.0, None))
    # Each joint's residual on its kept rows, N m (N), as the links-held fit reports its own.
    ru = r / w[js]
    residual = np.array([_rms(ru[js == i]) for i in range(nv)])
    joint, joint_std = _joint_inertia(robot, data.q, theta[:, 0], x[nf:], cov, free, nf, cols_b)
    return PayloadFit(theta[:, 0], std, theta[:, 1], theta[:, 2], body, x[nf:], delta_std,
                      joint, joint_std, residual)  # fmt: skip


def _joint_inertia(robot, Q, armature, delta, cov, free, nf, cols_b):
    """Each joint's rotor inertia as the held fit would see it: ``a_i + max_k M_ii(q_k; pi +
    delta) - max_k M_ii(q_k; pi)`` over the data's configurations (the URDF's links ``pi``,
    the tool body's change ``delta``), with its standard deviation to first order (module
    notes)."""
    model, mdata = robot.model, robot.model.createData()
    nv = robot.nv
    K = len(Q)
    zero = np.zeros(nv)
    M = np.empty((K, nv))  # the URDF's diagonal
    G = np.empty((K, nv, 10))  # d M_ii / d (the tool body's parameters)
    E = np.eye(nv)
    for k in range(K):
        M[k] = np.diag(pin.crba(model, mdata, Q[k]))
        Y0 = pin.computeJointTorqueRegressor(model, mdata, Q[k], zero, zero)[:, cols_b]
        for i in range(nv):
            Yi = pin.computeJointTorqueRegressor(model, mdata, Q[k], zero, E[i])[i, cols_b]
            G[k, i] = Yi - Y0[i]
    fitted = M + np.einsum("kip,p->ki", G, delta)
    at = fitted.argmax(axis=0)
    out = np.asarray(armature, float) + fitted[at, np.arange(nv)] - M.max(axis=0)
    index = {i: c for c, (i, j) in enumerate(free) if j == 0}
    std = np.full(nv, np.nan)
    for i in range(nv):
        c = np.zeros(cov.shape[0])
        c[nf:] = G[at[i], i]
        if i in index:
            c[index[i]] = 1.0
        std[i] = math.sqrt(max(float(c @ cov @ c), 0.0))
    return out, std


def _solve(A: np.ndarray, b: np.ndarray, nf: int, lam: float) -> np.ndarray:
    """Bounded ridge least squares: the first ``nf`` unknowns ``>= 0``, the rest free with a
    ridge ``lam`` toward 0."""
    from scipy.optimize import lsq_linear

    p = A.shape[1]
    R = np.zeros((p - nf, p))
    R[:, nf:] = math.sqrt(lam) * np.eye(p - nf)
    lower = np.concatenate([np.zeros(nf), np.full(p - nf, -np.inf)])
    return lsq_linear(np.vstack([A, R]), np.concatenate([b, np.zeros(p - nf)]),
                      bounds=(lower, np.full(p, np.inf)), method="bvls").x  # fmt: skip
