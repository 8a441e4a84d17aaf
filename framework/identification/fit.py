"""Fitting what an arm's URDF lacks to data: armature and friction, and optionally the links.

:func:`fit` solves ``tau = Y(q, v, a) theta`` (:mod:`rbfnn.identification.regressor`) for the
parameters the data determine, the others held at their prior.

**Links held** (the default). The links' torque is the URDF's (``Y_l pi_URDF``), so each joint's
three parameters act on its own torque alone and are fitted joint by joint: bounded least
squares (``scipy.optimize.lsq_linear``, every parameter ``>= 0``) of the torque less the
links' on ``q''_i``, ``q'_i`` and ``tanh(q'_i / eps)``. The joint's extra inertia, whatever
its cause, is then its armature.

**Links fitted** (``links=True``). The link parameters are fitted too, pulled toward the URDF's
by a Gaussian prior whose standard deviation is ``prior`` times each parameter's scale (the
body's mass ``m``, ``m l`` for the first moments and ``m l^2`` for the inertias, ``l`` its
radius of gyration about the joint), and kept physically consistent by fitting them in
Pinocchio's log-Cholesky parametrization (``pin.LogCholeskyParameters``: the pseudo-inertia
is ``U U^T`` with ``U`` upper triangular of positive diagonal, so no step can leave the
feasible set) with ``scipy.optimize.least_squares``. Each joint's rows are weighted by one over
its residual with the links held. An armature and its link's inertia about the joint axis are
nearly one column (on a first joint with a vertical axis, exactly one), and the rule that
separates them is:

- the **armature takes the lumped value**: it has no prior but its bound, while the link's
  inertia is pulled toward the URDF's; what the data ask beyond the URDF link is rotor;
- **the bound gives the rest to the link**: where the data ask for less inertia than the URDF
  link has, the armature stops at 0 and the link's inertia moves down from its prior.

The base parameters of the links are found on the data (:func:`~.regressor.base_parameters`,
the armature columns taken first): combinations outside them are not excited, and stay at the
URDF's values by the prior.

**Samples used.** Near zero velocity the Coulomb law is a step that the plant's smoothing,
a real arm's stiction and the filter's spread all blur differently, so a joint's rows within
the data's filter span of a speed below ``5 eps`` (and three times the velocity estimate's
noise) are not used for that joint.

**Uncertainty.** Each estimate's standard deviation has two parts, added in quadrature:

- the noise's: the square root of the diagonal of ``(A^T A)^-1 S (A^T A)^-1`` over the
  columns not at their bound (those at it: of all the free columns), with ``S`` the
  Bartlett-weighted (Newey-West) sum of the residual-weighted columns' products over lags up
  to twice the filter's span. Filtered residuals are correlated over that long, and counting
  every sample as independent would understate the uncertainty several times. Unfiltered
  data use lag 0, ``S = A^T diag(r^2) A``;
- the method's: how far the estimate moves when the same log is filtered with a cutoff
  :data:`~.data.SENSITIVITY` times lower (:attr:`~.data.IdentificationData.alternate`), and
  when the speed below which samples are left out is :data:`SLOW_SENSITIVITY` times higher
  (with the links held). The filter and that threshold are the method's free choices; what
  they do to the motion, the torque and the samples kept near reversals is an error no
  residual shows.

**What the data do not excite** keeps its prior (0 for friction, the model's own
``model.armature`` for the armature) with one warning naming it:

- a joint whose kept samples have an acceleration (velocity) RMS below ten times the
  estimate's noise does not excite its armature (viscous friction);
- one that does not move both ways, each in 5 % of its kept samples, does not excite its
  Coulomb friction;
- a column whose unit-norm version is within a distance ``0.02`` of the span of the joint's
  other excited columns (its relative singular value) is not told apart from them: the worst
  such column is dropped, in turn, until none is.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..parallel import one_blas_thread
from .model import Identification, link_entries, unit_names
from .regressor import (
    COULOMB_EPS,
    JOINT_PARAMETERS,
    base_parameters,
    joint_columns,
    link_parameters,
    link_regressor,
    link_torque,
)

if TYPE_CHECKING:
    from rbfnn.robots import Robot

    from .data import IdentificationData

__all__ = ["fit", "DEFAULT_PRIOR", "V_SLOW", "RHO_MIN", "hac_covariance", "log_cholesky"]

#: The prior's standard deviation on the link parameters, as a fraction of their scale.
DEFAULT_PRIOR = 0.2
#: A joint's samples slower than this many ``coulomb_eps`` (and their filter span) are not used.
V_SLOW = 5.0
#: The speed threshold is raised this many times to see what it does to the estimates.
SLOW_SENSITIVITY = 2.0
#: The least relative singular value of an excited column.
RHO_MIN = 0.02
#: An excited column's RMS is at least this many times its noise.
SIGNAL = 3.0
#: The least fraction of a joint's kept samples in each direction for its Coulomb friction.
BOTH_WAYS = 0.05
#: The data base set's threshold on the pivots of the unit-norm link columns.
DATA_TOL = 1e-4
#: With the links fitted, the rows' weights are refitted this many times.
REWEIGHT = 2


@one_blas_thread  # small matrices: BLAS threads only spin (300 times slower on two cores)
def fit(
    robot: Robot,
    data: IdentificationData,
    *,
    links: bool = False,
    coulomb_eps: float | None = None,
    prior: float = DEFAULT_PRIOR,
    warn: bool = True,
) -> Identification:
    """Fit the armature and friction of each joint (and with ``links``, the links) to data.

    See the module's notes for the method, the samples used, the uncertainty and what counts
    as not excited.

    Parameters
    ----------
    robot : Robot
        The arm as the URDF (and any declared rotor inertia, ``model.armature``, the
        armature's prior) describes it.
    data : IdentificationData
        States and the torques acting at them (:mod:`rbfnn.identification.data`).
    links : bool
        Fit the link parameters too (see the module's notes for how the armature and the
        link's inertia are told apart).
    coulomb_eps : float, optional
        The Coulomb law's velocity scale, rad/s: default the data's own plant's (a simulated
        run's ``coulomb_eps``), else :data:`~.regressor.COULOMB_EPS`.
    prior : float
        With ``links``, the prior's relative standard deviation on the link parameters.
    warn : bool
        Warn once naming every parameter that the data do not excite.

    Returns
    -------
    Identification

    Raises
    ------
    rbfnn.errors.ParameterError
        Data of another arm, a bad ``coulomb_eps`` or ``prior``, or no sample left to fit.
    """
    if data.v.shape[1] != robot.nv or data.q.shape[1] != robot.nq:
        raise ParameterError(
            f"The data of fit have {data.q.shape[1]} configuration and {data.v.shape[1]} "
            f"velocity coordinates but {robot.name} has nq = {robot.nq}, nv = {robot.nv}; "
            "expected data of the same arm."
        )
    eps = coulomb_eps if coulomb_eps is not None else data.source.get("coulomb_eps")
    eps = float(COULOMB_EPS if eps is None else eps)
    if not (math.isfinite(eps) and eps > 0):
        raise ParameterError(
            f"The 'coulomb_eps' parameter of fit must be a positive velocity, rad/s. Got "
            f"{coulomb_eps!r} instead."
        )
    if not (math.isfinite(prior) and prior > 0):
        raise ParameterError(
            f"The 'prior' parameter of fit must be a positive fraction. Got {prior!r} instead."
        )
    keep = _kept_rows(data, eps)
    known = link_torque(robot, data.q, data.v, data.a)
    cols = joint_columns(data.v, data.a, eps)
    priors = np.stack([np.asarray(robot.model.armature, float), np.zeros(robot.nv),
                       np.zeros(robot.nv)], axis=1)  # fmt: skip
    lag = _lag(data)
    joints = [
        _fit_joint(cols[:, i], data.tau[:, i] - known[:, i], keep[:, i], priors[i], data, i, lag)
        for i in range(robot.nv)
    ]
    theta = np.array([j.theta for j in joints])
    std = np.array([j.std for j in joints])
    excited = np.array([j.excited for j in joints])
    residual = np.array([j.residual for j in joints])
    sv = np.concatenate([j.singular for j in joints])
    condition = float(sv.max() / sv.min()) if sv.size and sv.min() > 0 else math.inf
    source = {**data.source, "samples": len(data), "links": "fitted" if links else "URDF"}
    link_doc = None
    if links:
        lf = _fit_links(robot, data, cols, keep, theta, excited, residual, priors, prior, lag)
        theta, std, residual, condition = lf.theta, lf.std, lf.residual, lf.condition
        link_doc = lf.links
        source["link_base"] = {"identifiable": lf.structural_rank, "excited": lf.data_rank}
        notes = [j.reasons for j in joints]
        if warn and lf.data_rank < lf.structural_rank:
            warnings.warn(
                f"The data excite {lf.data_rank} of the {lf.structural_rank} identifiable "
                f"combinations of {robot.name}'s link parameters; the others keep the URDF's "
                "values.",
                stacklevel=2,
            )
    else:
        notes = [j.reasons for j in joints]
    if data.alternate is not None:
        # The same samples through a lower cutoff: how far the filter alone moves each
        # estimate is part of its uncertainty.
        alt = fit(robot, data.alternate, links=links, coulomb_eps=eps, prior=prior, warn=False)
        # Where the lower cutoff leaves a parameter undetermined (a short log), it says
        # nothing of the filter's effect: the estimate stands for it.
        other = np.stack([np.where(alt.excited[p], alt.value(p), theta[:, j])
                          for j, p in enumerate(JOINT_PARAMETERS)], axis=1)  # fmt: skip
        std = np.sqrt(std**2 + (theta - other) ** 2)
        source["cutoff_sensitivity_hz"] = data.alternate.source.get("cutoff_hz")
    # The rows kept with the speed threshold doubled: the method's other free choice.
    keep2 = _kept_rows(data, eps, SLOW_SENSITIVITY)
    slow = [
        _fit_joint(cols[:, i], data.tau[:, i] - known[:, i], keep2[:, i], priors[i], data, i,
                   lag)
        for i in range(robot.nv)
    ]  # fmt: skip
    slower = np.array([j.theta for j in slow])
    held = np.array([j.theta for j in joints])  # the links-held fit on the rows kept
    both = np.array([j.excited for j in joints]) & np.array([j.excited for j in slow])
    moved = np.where(both, held - slower, 0.0)
    std = np.sqrt(std**2 + moved**2)
    if warn:
        _warn_unexcited(robot, notes, priors, data.source)
    return Identification(
        arm=robot.name,
        joints=robot.velocity_joint_names,
        armature=theta[:, 0],
        viscous=theta[:, 1],
        coulomb=theta[:, 2],
        armature_std=std[:, 0],
        viscous_std=std[:, 1],
        coulomb_std=std[:, 2],
        excited={p: excited[:, j] for j, p in enumerate(JOINT_PARAMETERS)},
        residual=residual,
        condition=condition,
        links=link_doc,
        coulomb_eps=eps,
        source=source,
        units=unit_names(robot),
    )


def _kept_rows(data: IdentificationData, eps: float, factor: float = 1.0) -> np.ndarray:
    """(K, nv) bool: the samples each joint's fit uses (see the module's notes)."""
    from scipy.ndimage import binary_dilation

    slow = np.abs(data.v) < factor * np.maximum(V_SLOW * eps, 3.0 * data.noise_v)[None, :]
    width = int(math.ceil(data.span / data.dt)) if data.span > 0 else 0
    if width:
        structure = np.ones((2 * width + 1, 1), dtype=bool)
        slow = binary_dilation(slow, structure=structure)
    return ~slow


def _lag(data: IdentificationData) -> int:
    """Lags of the covariance's Bartlett sum: twice the filter's span, in samples."""
    return int(math.ceil(2.0 * data.span / data.dt)) if data.span > 0 else 0


def hac_covariance(
    A: np.ndarray, r: np.ndarray, index: np.ndarray, segment: np.ndarray, lag: int
) -> np.ndarray:
    """Newey-West covariance of least-squares estimates with correlated residuals.

    Parameters
    ----------
    A : numpy.ndarray, shape (n, p)
        The regressor's rows used.
    r : numpy.ndarray, shape (n,)
        Their residuals.
    index : numpy.ndarray of int, shape (n,)
        Each row's sample number (lags are counted in samples, gaps included).
    segment : numpy.ndarray of int, shape (n,)
        Each row's stretch: rows of different stretches are not correlated.
    lag : int
        Largest lag of the Bartlett sum.

    Returns
    -------
    numpy.ndarray, shape (p, p)
        ``B S B`` with ``B = (A^T A)^-1`` and ``S`` the Bartlett-weighted sum of the products
        of the rows' scores ``g_k = A_k^T r_k`` over lags ``0 .. lag``.
    """
    p = A.shape[1]
    if len(index) == 0:
        return np.full((p, p), np.nan)
    n = int(index.max() - index.min()) + 1
    G = np.zeros((n, p))
    seg = np.full(n, -1)
    G[index - index.min()] = A * r[:, None]
    seg[index - index.min()] = segment
    S = _bartlett(G, seg, lag)
    try:
        B = np.linalg.inv(A.T @ A)
    except np.linalg.LinAlgError:
        return np.full((p, p), np.nan)
    return B @ S @ B


@dataclass
class _JointFit:
    theta: np.ndarray  # (3,)
    std: np.ndarray  # (3,)
    excited: np.ndarray  # (3,) bool
    residual: float
    singular: np.ndarray  # singular values of the unit-norm free columns
    reasons: dict[int, str]  # why a parameter is not excited


def _fit_joint(
    C: np.ndarray,
    y: np.ndarray,
    keep: np.ndarray,
    prior: np.ndarray,
    data: IdentificationData,
    i: int,
    lag: int,
) -> _JointFit:
    """One joint's armature, viscous and Coulomb friction, links held (module notes)."""
    from scipy.optimize import lsq_linear

    rows = np.flatnonzero(keep)
    A, b = C[rows], y[rows]
    reasons = _unexcited(A, data, i)
    free = np.array([j not in reasons for j in range(3)])
    theta, std = prior.astype(float).copy(), np.full(3, np.nan)
    singular = np.zeros(0)
    if not free.any() or len(rows) < 3:
        r = b - A @ theta if len(rows) else np.zeros(0)
        return _JointFit(theta, std, free, _rms(r), singular, reasons)
    rhs = b - A[:, ~free] @ prior[~free]
    Af = A[:, free]
    sol = lsq_linear(Af, rhs, bounds=(0.0, np.inf), method="bvls")
    theta[free] = sol.x
    r = rhs - Af @ sol.x
    index, seg = rows, data.segment[rows]
    cov_all = hac_covariance(Af, r, index, seg, lag)
    s = np.sqrt(np.clip(np.diag(cov_all), 0.0, None))
    active = sol.x > 0
    if active.any() and not active.all():
        cov = hac_covariance(Af[:, active], r, index, seg, lag)
        s[active] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    std[free] = s
    norms = np.linalg.norm(Af, axis=0)
    singular = np.linalg.svd(Af / np.where(norms > 0, norms, 1.0), compute_uv=False)
    return _JointFit(theta, std, free, _rms(r), singular, reasons)


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(r**2))) if len(r) else math.nan


def _unexcited(A: np.ndarray, data: IdentificationData, i: int) -> dict[int, str]:
    """Which of a joint's three columns (over its kept rows) the data do not excite, and why."""
    n = len(A)
    if n < 3 * 10:
        why = f"{n} samples away from rest, too few"
        return dict.fromkeys(range(3), why)
    reasons: dict[int, str] = {}
    rms = np.sqrt(np.mean(A**2, axis=0))
    noise = (data.noise_a[i], data.noise_v[i])
    for j, what in ((0, "acceleration"), (1, "velocity")):
        if rms[j] <= 0 or rms[j] < SIGNAL * noise[j]:
            reasons[j] = f"its {what} RMS {rms[j]:.2g} is within {SIGNAL:g} times its noise"
    up, down = np.mean(A[:, 1] > 0), np.mean(A[:, 1] < 0)
    if min(up, down) < BOTH_WAYS:
        reasons[2] = f"it moves one way only ({up:.0%} of samples up, {down:.0%} down)"
    names = ("acceleration", "velocity", "Coulomb")
    while True:
        live = [j for j in range(3) if j not in reasons]
        if len(live) < 2:
            return reasons
        U = A[:, live] / np.where(rms[live] > 0, rms[live] * math.sqrt(n), 1.0)
        rho = []
        for k in range(len(live)):
            others = np.delete(U, k, axis=1)
            coef, *_ = np.linalg.lstsq(others, U[:, k], rcond=None)
            rho.append(float(np.linalg.norm(U[:, k] - others @ coef)))
        worst = int(np.argmin(rho))
        if rho[worst] >= RHO_MIN:
            return reasons
        others = ", ".join(names[live[k]] for k in range(len(live)) if k != worst)
        reasons[live[worst]] = (
            f"its column is nearly that of the {others} (relative singular value {rho[worst]:.2g})"
        )


def _warn_unexcited(
    robot: Robot, notes: list[dict[int, str]], priors: np.ndarray, source: dict[str, Any]
) -> None:
    parts = []
    units = unit_names(robot)
    for i, reasons in enumerate(notes):
        for j, why in sorted(reasons.items()):
            p = JOINT_PARAMETERS[j]
            parts.append(
                f"the {p} of {robot.velocity_joint(i)} ({why}; kept at "
                f"{priors[i, j]:g} {units[i][p]})"
            )
    if parts:
        where = source.get("file") or source.get("kind") or "The data"
        warnings.warn(
            f"{where}: the data do not excite " + "; ".join(parts) + ".",
            stacklevel=3,
        )


# --------------------------------------------------------------------------- links fitted
def log_cholesky(inertia: pin.Inertia, floor: float = 1e-12) -> np.ndarray:
    """The log-Cholesky parameters (10,) of a physically consistent inertia (Pinocchio's
    order ``[alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3]``): the pseudo-inertia ``J = U
    U^T``, ``U = e^alpha [[e^d1, s12, s13, t1], [0, e^d2, s23, t2], [0, 0, e^d3, t3],
    [0, 0, 0, 1]]``. A pseudo-inertia on the boundary of the feasible set (a point mass, a
    rod) is moved inside it by ``floor`` times its largest eigenvalue."""
    J = np.asarray(inertia.toPseudoInertia().toMatrix(), dtype=float)
    lam = np.linalg.eigvalsh(J)
    J = J + max(0.0, floor * lam.max() - lam.min()) * np.eye(4)
    P = np.eye(4)[::-1]
    U = P @ np.linalg.cholesky(P @ J @ P) @ P
    alpha = math.log(U[3, 3])
    u = U / U[3, 3]
    return np.array([alpha, math.log(u[0, 0]), math.log(u[1, 1]), math.log(u[2, 2]),
                     u[0, 1], u[1, 2], u[0, 2], u[0, 3], u[1, 3], u[2, 3]])  # fmt: skip


def _pi_of(phi: np.ndarray, nb: int) -> tuple[np.ndarray, np.ndarray]:
    """Dynamic parameters (10 nb,) and their block Jacobian (nb, 10, 10) of log-Cholesky ones."""
    pis, jac = np.empty(10 * nb), np.empty((nb, 10, 10))
    for b in range(nb):
        lc = pin.LogCholeskyParameters(phi[10 * b : 10 * b + 10])
        pis[10 * b : 10 * b + 10] = lc.toDynamicParameters()
        jac[b] = lc.calculateJacobian()
    return pis, jac


def _scales(robot: Robot) -> np.ndarray:
    """Each link parameter's scale (10 nb,): ``m``, ``m l`` and ``m l^2``, ``l`` the body's
    radius of gyration about its joint (``sqrt(tr I_o / 2 m)``)."""
    out = []
    for i in range(1, robot.model.njoints):
        Y = robot.model.inertias[i]
        m = max(float(Y.mass), 1e-9)
        p = np.asarray(Y.toDynamicParameters())
        length = math.sqrt(max(p[4] + p[6] + p[9], 1e-12) / (2.0 * m))
        out.append([m, *([m * length] * 3), *([m * length**2] * 6)])
    return np.concatenate(out)


@dataclass
class _LinkFit:
    theta: np.ndarray  # (nv, 3)
    std: np.ndarray  # (nv, 3)
    residual: np.ndarray  # (nv,)
    condition: float
    links: dict[str, dict[str, Any]]
    structural_rank: int
    data_rank: int


def _fit_links(
    robot: Robot,
    data: IdentificationData,
    cols: np.ndarray,
    keep: np.ndarray,
    theta0: np.ndarray,
    excited: np.ndarray,
    residual0: np.ndarray,
    priors: np.ndarray,
    prior: float,
    lag: int,
) -> _LinkFit:
    """Links and joints together (module notes).

    Each joint's rows are weighted by one over its residual, starting from the links-held
    fit's and refitted :data:`REWEIGHT` times (so that the weights come to be the noise's,
    not the URDF's error). Each solve is the linear ridge problem with the joints' bounds
    (``lsq_linear``); where a body's solution is not physically consistent, the log-Cholesky
    problem (``least_squares``) is solved from its nearest consistent inertia instead.
    """
    from scipy.optimize import least_squares, lsq_linear

    nv, nb = robot.nv, robot.model.njoints - 1
    P = 10 * nb
    Yl = link_regressor(robot, data.q, data.v, data.a)  # (K, nv, P)
    free = [(i, j) for i in range(nv) for j in range(3) if excited[i, j]]
    nf = len(free)
    fixed = np.where(excited, 0.0, priors)  # (nv, 3): what the unexcited parameters hold
    ks, js = np.nonzero(keep)  # rows (sample, joint)
    Al0 = Yl[ks, js]
    Aj0 = np.zeros((len(ks), nf))
    for c, (i, j) in enumerate(free):
        on = js == i
        Aj0[on, c] = cols[ks[on], i, j]
    y0 = data.tau[ks, js] - np.einsum("rp,rp->r", cols[ks, js], fixed[js])
    pi0, scale = link_parameters(robot), _scales(robot) * prior
    floor = 1e-9 * max(float(np.sqrt(np.mean(data.tau**2))), 1e-12)
    sigma = np.maximum(np.nan_to_num(residual0, nan=1.0), floor)
    lower = np.concatenate([np.full(P, -np.inf), np.zeros(nf)])
    upper = np.full(P + nf, np.inf)
    prior_rows = np.hstack([np.diag(1.0 / scale), np.zeros((P, nf))])
    for _ in range(REWEIGHT + 1):
        w = 1.0 / sigma[js]
        Al, Aj, y = Al0 * w[:, None], Aj0 * w[:, None], y0 * w
        A = np.vstack([np.hstack([Al, Aj]), prior_rows])
        b = np.concatenate([y, pi0 / scale])
        x = lsq_linear(A, b, bounds=(lower, upper), method="trf", lsmr_tol="auto").x
        r = (A[: len(ks)] @ x - y) / w
        sigma = np.maximum(np.array([_rms(r[js == i]) for i in range(nv)]), floor)
    pis, th = x[:P], x[P:]
    if not all(_consistent(pis[10 * b : 10 * b + 10]) for b in range(nb)):
        phi = np.concatenate([log_cholesky(_nearest(pis[10 * b : 10 * b + 10]))
                              for b in range(nb)])  # fmt: skip

        def fun(z):
            p_, _ = _pi_of(z[:P], nb)
            return np.concatenate([Al @ p_ + Aj @ z[P:] - y, (p_ - pi0) / scale])

        def jac(z):
            D = _block(_pi_of(z[:P], nb)[1])
            return np.vstack([np.hstack([Al @ D, Aj]),
                              np.hstack([D / scale[:, None], np.zeros((P, nf))])])  # fmt: skip

        z0 = np.concatenate([phi, np.maximum(th, 1e-12)])
        sol = least_squares(fun, z0, jac=jac, bounds=(lower, upper), method="trf",
                            max_nfev=100)  # fmt: skip
        pis, th = _pi_of(sol.x[:P], nb)[0], sol.x[P:]
    theta = fixed.copy()
    for c, (i, j) in enumerate(free):
        theta[i, j] = th[c]
    r = (Al @ pis + Aj @ th - y) / w
    residual = np.array([_rms(r[js == i]) for i in range(nv)])
    # Uncertainty: the sandwich, the data's rows Bartlett-summed over time, and the prior's.
    Jd, Jp = np.hstack([Al, Aj]), prior_rows
    A3, R3 = _by_sample(Jd, Al @ pis + Aj @ th - y, ks, len(data))
    g = np.einsum("kjp,kj->kp", A3, R3)
    S = _bartlett(g, data.segment, lag) + Jp.T @ Jp
    try:
        B = np.linalg.inv(Jd.T @ Jd + Jp.T @ Jp)
    except np.linalg.LinAlgError:
        B = np.full((P + nf, P + nf), np.nan)
    cov = B @ S @ B
    std = np.full((nv, 3), np.nan)
    for c, (i, j) in enumerate(free):
        std[i, j] = math.sqrt(max(cov[P + c, P + c], 0.0))
    inertias = [pin.Inertia.FromDynamicParameters(pis[10 * b : 10 * b + 10]) for b in range(nb)]
    entries = link_entries(robot, inertias)
    _link_std(robot, entries, pis, cov[:P, :P])
    structural = base_parameters(robot).rank
    base = base_parameters(robot, Al, joint=Aj, tol=DATA_TOL)
    # Condition of the free columns (the data's base link columns and the joints'), unit norm.
    M = np.hstack([Al[:, base.independent], Aj])
    norms = np.linalg.norm(M, axis=0)
    sv = np.linalg.svd(M / np.where(norms > 0, norms, 1.0), compute_uv=False)
    condition = float(sv.max() / sv.min()) if sv.min() > 0 else math.inf
    return _LinkFit(theta, std, residual, condition, entries, structural, base.rank)


def _block(blocks: np.ndarray) -> np.ndarray:
    """The block-diagonal matrix of ``blocks`` (nb, 10, 10)."""
    nb = len(blocks)
    D = np.zeros((10 * nb, 10 * nb))
    for b in range(nb):
        D[10 * b : 10 * b + 10, 10 * b : 10 * b + 10] = blocks[b]
    return D


def _consistent(params: np.ndarray) -> bool:
    """Whether a body's dynamic parameters are physically consistent (pseudo-inertia > 0)."""
    J = pin.PseudoInertia.FromDynamicParameters(params).toMatrix()
    return bool(np.linalg.eigvalsh(J).min() > 0)


def _nearest(params: np.ndarray, floor: float = 1e-9) -> pin.Inertia:
    """A consistent inertia near a body's parameters: its pseudo-inertia with its eigenvalues
    raised to at least ``floor`` times the largest."""
    J = pin.PseudoInertia.FromDynamicParameters(params).toMatrix()
    lam, U = np.linalg.eigh(0.5 * (J + J.T))
    lam = np.maximum(lam, floor * max(lam.max(), 1e-12))
    return pin.PseudoInertia.FromMatrix((U * lam) @ U.T).toInertia()


def _by_sample(J: np.ndarray, r: np.ndarray, ks: np.ndarray, K: int):
    """Rows (sample, joint) regrouped by sample: (K, rows per sample, p) and (K, ...)."""
    counts = np.bincount(ks, minlength=K)
    width = int(counts.max()) if len(counts) else 0
    A3 = np.zeros((K, width, J.shape[1]))
    R3 = np.zeros((K, width))
    slot = np.zeros(K, int)
    for row, k in enumerate(ks):
        A3[k, slot[k]] = J[row]
        R3[k, slot[k]] = r[row]
        slot[k] += 1
    return A3, R3


def _bartlett(g: np.ndarray, segment: np.ndarray, lag: int) -> np.ndarray:
    """The Bartlett-weighted sum of the score products ``g_k g_{k+l}^T`` (``g`` (K, p), one row
    per sample) over lags ``l = 0 .. lag`` within a stretch (``segment`` (K,), -1: none)."""
    S = g.T @ g
    for lo in range(1, min(lag, len(g) - 1) + 1):
        same = (segment[lo:] == segment[:-lo]) & (segment[lo:] >= 0)
        C = (g[lo:] * same[:, None]).T @ g[:-lo]
        S += (1.0 - lo / (lag + 1)) * (C + C.T)
    return S


def _link_std(
    robot: Robot, entries: dict[str, dict[str, Any]], pis: np.ndarray, cov_pi: np.ndarray
) -> None:
    """Add ``mass_std``, ``com_std`` and ``inertia_std`` to each link entry (first order in
    the dynamic parameters' covariance ``cov_pi``)."""
    from .model import _body_frames

    for name, (joint, placement) in _body_frames(robot).items():
        b = joint - 1
        p = pis[10 * b : 10 * b + 10]
        C = cov_pi[10 * b : 10 * b + 10, 10 * b : 10 * b + 10]

        def local(params, placement=placement):
            Y = placement.actInv(pin.Inertia.FromDynamicParameters(params))
            return np.concatenate([[Y.mass], Y.lever, np.asarray(Y.inertia).ravel()])

        f0 = local(p)
        D = np.empty((13, 10))
        for k in range(10):
            h = 1e-7 * max(1.0, abs(p[k]))
            dp = p.copy()
            dp[k] += h
            D[:, k] = (local(dp) - f0) / h
        var = np.clip(np.einsum("ij,jk,ik->i", D, C, D), 0.0, None)
        s = np.sqrt(var)
        entries[name]["mass_std"] = float(s[0])
        entries[name]["com_std"] = s[1:4].tolist()
        entries[name]["inertia_std"] = s[4:].reshape(3, 3).tolist()
