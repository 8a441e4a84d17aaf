"""The adaptive feedforward RBF neural-network controller (RBFNN-O and RBFNN-L).

``tau = K2 e2 + W^T S(Z_d)`` with ``Z_d = [q_d, q'_d, q''_d]`` and the learning law (paper, eq.
(18)-(19)) ``W_i' = Gamma_i (S(Z_d) e2_i - delta W_i)``, where the switching delta-modification
``delta = 0`` while ``||W_i|| < W0`` and ``delta = delta0`` otherwise. The law is integrated at the
control rate (forward Euler): the torque of tick ``k`` uses the weights from before that tick's
update.

RBFNN-O puts the hidden nodes where K-means places them along the sampled ``Z_d``; RBFNN-L puts
them on a lattice. Both are this one class with different ``centers``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..defaults import (
    DEFAULT_M,
    auto_nodes,
    default_gamma,
    default_w0,
    feature_energy,
    learning_step,
)
from ..deprecation import DEPRECATED, renamed
from ..errors import ParameterError
from ..nodes import (
    KMEANS_MAX_SAMPLES,
    NODE_SCHEMES,
    lattice_centers,
    lattice_levels_for,
    network_input,
    place_nodes,
    sample_zd,
    scheme_sigma,
)
from ..rbf import GaussianRBF
from ..validation import (
    as_gain,
    check_choice,
    check_finite_scalar,
    check_flag,
    check_int,
    check_positive_scalar,
    finite_array,
    fmt,
)
from .base import (
    NetworkTerms,
    PDController,
    PDTerms,
    _is_auto,
    check_learning_rate,
    check_state_keys,
    state_array,
)
from .knowledge import Knowledge, load_knowledge
from .law import SwitchingDelta, pd_feedback

if TYPE_CHECKING:
    from ..result import Result

__all__ = ["RBFNN", "FrozenRBFNN"]


def _check_levels(levels: Any) -> Any:
    """RBFNN's ``lattice_levels``: a level count (int >= 1) or explicit finite levels."""
    try:
        arr = np.asarray(levels, dtype=float)
    except (TypeError, ValueError):  # not numbers, or ragged
        arr = np.array([np.nan])
    if arr.ndim == 0 and np.ndim(levels) == 0:
        return check_int(levels, "lattice_levels", "RBFNN")
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(
            "The 'lattice_levels' parameter of RBFNN must be a number of levels (an integer >= 1) "
            f"or a 1-D array of finite levels. Got {fmt(levels)} instead."
        )
    return levels


class RBFNN(PDController):
    """Adaptive feedforward RBFNN control.

    Parameters
    ----------
    K1, K2 : see :class:`~rbfnn.controllers.base.PDController`.
    centers : {"kmeans", "lattice", "random", "lhs"} or array_like of shape (m, 3n)
        Node placement. ``"kmeans"``: ``m`` K-means centres over ``Z_d`` sampled at the control
        rate over ``kmeans_periods`` periods (or the first ``kmeans_samples`` ticks), evenly
        subsampled to at most :data:`KMEANS_MAX_SAMPLES` samples.
        ``"lattice"``: ``lattice_levels`` levels per input. ``"random"``, ``"lhs"``: ``m``
        nodes (40 with ``m="auto"``) uniformly at random or by a Latin hypercube in the box
        the sampled ``Z_d`` spans (:func:`rbfnn.nodes.box_centers`). An array is used as given.
    m : int or "auto"
        Number of K-means nodes (paper: 20). ``"auto"`` (default): the fewest of
        :data:`rbfnn.defaults.AUTO_M` whose predicted tracking floor (the capacity check,
        :func:`rbfnn.defaults.auto_nodes`) is below :func:`rbfnn.defaults.floor_target`.
    sigma : float or "auto"
        Gaussian width (paper: 1.1). ``"auto"`` with ``m="auto"``: the width the same check
        chose with the nodes (the spacing rule, unless another width predicts a floor
        :data:`rbfnn.defaults.WIDTH_GAIN` times lower). Otherwise ``"auto"`` is the scheme's rule,
        :func:`rbfnn.nodes.scheme_sigma` (the node spacing for K-means and an array; at least
        the orbit's distance from the nodes for the box-filling schemes).
    gamma : float, array_like of shape (nv,), or "auto"
        Learning rate ``Gamma`` (paper: 6). ``"auto"``: proportional to ``K2``, see
        :func:`rbfnn.defaults.default_gamma`.
    gamma_rate : float, optional
        With ``gamma="auto"``: ``rho`` of :func:`rbfnn.defaults.default_gamma`, 1/s, so
        ``Gamma_i = gamma_rate * K2_i`` (default: from the node count and how the orbit
        excites the nodes, about 2 on 40 K-means nodes, :func:`rbfnn.defaults.default_rate`).
        It sets the rule on every joint at once, which a scalar ``gamma`` cannot do on arms
        whose joints' ``K2`` differ a hundredfold (a sweep over learning rates). Not with an
        explicit ``gamma``.
    w0 : float or "auto"
        Switching threshold ``W0`` of the delta-modification, on each column norm (paper: 10).
        ``"auto"``: above the weights the nominal torques need, see
        :func:`rbfnn.defaults.default_w0`.
    delta0 : float
        Leakage ``delta0`` applied to a column whose norm reached ``w0``.
    lattice_levels : int or array_like
        For ``"lattice"``: levels per input, an integer (evenly spaced over the sampled range of
        each input) or explicit levels shared by all inputs (paper: ``[-1, 0, 1]``).
    seed, n_init : int
        K-means ``random_state`` and restarts.
    kmeans_periods : float
        Length of the K-means sample, in periods (used when ``kmeans_samples`` is None).
    kmeans_samples : int, optional
        Number of ticks of ``Z_d`` to cluster instead (paper: the first 6300 at 0.01 s).
        Above :data:`KMEANS_MAX_SAMPLES`, every ``ceil(kmeans_samples / KMEANS_MAX_SAMPLES)``-th
        of them.
    initial_weight : float
        The value every weight starts at (paper: 0).
    start_from : Knowledge or path, optional
        Start from what an earlier run learned (a warm start): its nodes, its width (unless
        ``sigma`` is given) and its weights ``W_bar`` in place of ``initial_weight`` (see
        :class:`~rbfnn.controllers.knowledge.Knowledge`; ``rbfnn run`` writes one as
        ``DIR/weights.npz``). Checked against the arm at setup. Not with an array of
        ``centers``.
    guard : bool
        Let the learning guard act where a joint's measured error rises above its best period
        (:mod:`rbfnn.controllers.guard`; the rule is in :mod:`rbfnn.defaults`). False: the
        plain law of the paper whatever happens.
    weights0, weights : deprecated
        The former names of ``initial_weight`` and ``start_from``.

    Attributes
    ----------
    centers_ : numpy.ndarray, shape (m, 3n)
    sigma_ : float
    gamma_ : numpy.ndarray, shape (nv,)
    w0_ : float
    law_ : SwitchingDelta
        The learning law with its constants (``Gamma dt``, the leakage step, ``W0``).
    weights_ : numpy.ndarray, shape (m, nv)
        The adapted ``W`` (column ``i`` drives joint ``i``): what the network has learned,
        from ``initial_weight`` or ``start_from`` at :meth:`reset`.
    switched_ : numpy.ndarray of int, shape (nv,)
        Ticks each joint's column spent with the delta-modification on.
    capacity_ : rbfnn.capacity.Capacity
        With ``m="auto"``: the capacity check of the nodes chosen (their predicted floor).
    """

    name = "rbfnn"
    learns = True

    def __init__(
        self,
        K1: Any = "auto",
        K2: Any = "auto",
        *,
        centers: str | ArrayLike = "kmeans",
        m: int | str = "auto",
        sigma: Any = "auto",
        gamma: Any = "auto",
        gamma_rate: float | None = None,
        w0: Any = "auto",
        delta0: float = 0.01,
        lattice_levels: Any = 3,
        seed: int = 0,
        n_init: int = 10,
        kmeans_periods: float = 1.0,
        kmeans_samples: int | None = None,
        initial_weight: float = 0.0,
        start_from: Any = None,
        guard: bool = True,
        weights0: float = DEPRECATED,
        weights: Any = DEPRECATED,
    ) -> None:
        super().__init__(K1, K2)
        owner = type(self).__name__
        self.guard = check_flag(guard, "guard", owner)
        initial_weight = renamed(owner, "weights0", weights0, "initial_weight", initial_weight, 0.0)
        start_from = renamed(owner, "weights", weights, "start_from", start_from, None)
        if isinstance(centers, str):
            check_choice(centers, "centers", "RBFNN", NODE_SCHEMES, other="an array (m, 3n)")
        else:
            centers = finite_array(centers, "centers", "RBFNN", ndim=2, shape="(m, 3n)")
        self.centers = centers
        self.m = m if _is_auto(m) else check_int(m, "m", owner)
        if not _is_auto(sigma):
            check_positive_scalar(sigma, "sigma", owner)
        self.sigma = sigma
        self.gamma, self.gamma_rate = check_learning_rate(gamma, gamma_rate, owner)
        self.w0 = w0 if _is_auto(w0) else check_positive_scalar(w0, "w0", owner)
        self.delta0 = check_positive_scalar(delta0, "delta0", owner, allow_zero=True)
        self.lattice_levels = _check_levels(lattice_levels)
        self.seed = check_int(seed, "seed", owner, minimum=0)
        self.n_init = check_int(n_init, "n_init", owner)
        self.kmeans_periods = check_positive_scalar(kmeans_periods, "kmeans_periods", owner)
        self.kmeans_samples = (
            None if kmeans_samples is None else check_int(kmeans_samples, "kmeans_samples", owner)
        )
        self.initial_weight = check_finite_scalar(initial_weight, "initial_weight", "RBFNN")
        self.start_from = start_from
        self._knowledge = None if start_from is None else load_knowledge(start_from, owner)
        if self._knowledge is not None and not isinstance(centers, str):
            raise ParameterError(
                f"The 'start_from' parameter of {owner} brings its own nodes; it cannot be "
                "combined with an array of centers. Give one."
            )

    # --------------------------------------------------------------------------- setup
    def _setup(self, robot, trajectory, dt):
        super()._setup(robot, trajectory, dt)

        p = 3 * robot.nv
        known = self._knowledge
        chosen = None  # the width m="auto" chose with its nodes
        # At high control rates a period holds millions of near-duplicate ticks: K-means and the
        # width rules see every stride-th of them, at most KMEANS_MAX_SAMPLES.
        _, Z = sample_zd(
            trajectory,
            dt,
            ticks=self.kmeans_samples,
            periods=self.kmeans_periods,
            max_samples=KMEANS_MAX_SAMPLES,
        )
        if known is not None:
            known.check(robot, type(self).__name__)
            c = known.centers
        elif isinstance(self.centers, str):
            if self.centers == "kmeans" and _is_auto(self.m):
                width = None if _is_auto(self.sigma) else float(self.sigma)
                given = None if _is_auto(self.gamma) else self._gamma(robot)
                c, chosen, self.capacity_ = auto_nodes(
                    robot, trajectory, dt, Z, self.K1_, self.K2_, given,
                    rate=self.gamma_rate, sigma=width, seed=self.seed, n_init=self.n_init,
                    friction=self.friction_,
                )  # fmt: skip
            elif self.centers == "lattice":
                lv = self.lattice_levels
                if np.ndim(lv) == 0:
                    levels = lattice_levels_for(Z, check_int(lv, "lattice_levels", "RBFNN"))
                    c = lattice_centers(levels)
                else:
                    c = lattice_centers(lv, p)
            else:  # m nodes by K-means, at random or by a Latin hypercube
                m = DEFAULT_M if _is_auto(self.m) else self.m
                if self.centers == "kmeans" and m > len(Z):
                    raise ParameterError(
                        f"The 'm' parameter of RBFNN ({m} nodes) exceeds the {len(Z)} samples "
                        "of Z_d used for K-means; use fewer nodes or more samples."
                    )
                c = place_nodes(Z, self.centers, m, seed=self.seed, n_init=self.n_init,
                                owner="RBFNN")  # fmt: skip
        else:
            c = self.centers
        if c.shape[1] != p:
            raise ParameterError(
                f"The 'centers' parameter of RBFNN must have 3 * nv = {p} columns for this "
                f"robot. Got {c.shape[1]} instead."
            )
        self.centers_ = c
        if not _is_auto(self.sigma):
            self.sigma_ = float(self.sigma)
        elif known is not None:
            self.sigma_ = known.sigma
        elif chosen is not None:
            self.sigma_ = chosen
        else:  # an array of centers takes the spacing rule, as K-means nodes do
            scheme = self.centers if isinstance(self.centers, str) else "kmeans"
            self.sigma_ = scheme_sigma(c, Z, scheme)
        self.rbf_ = GaussianRBF(c, self.sigma_)
        self.gamma_ = self._gamma(robot, Z, dt)
        self.w0_ = default_w0(robot, trajectory, self.rbf_.m) if _is_auto(self.w0) else self.w0
        self.law_ = SwitchingDelta(self.gamma_, self.delta0, self.w0_, dt)

    def _gamma(self, robot, Z=None, dt=None) -> np.ndarray:
        """The learning rate ``Gamma`` (nv,): the one given, ``gamma_rate * K2``, or the rule of
        :func:`rbfnn.defaults.default_gamma` for this network's features along ``Z`` (their
        count and ``mean |S|^2``, capped by ``max |S|^2``)."""
        if not _is_auto(self.gamma):
            return as_gain(self.gamma, "gamma", "RBFNN", robot.nv, allow_zero=True)
        if self.gamma_rate is not None or Z is None:
            return default_gamma(self.K2_, self.gamma_rate)
        self.energy_ = feature_energy(self.centers_, self.sigma_, Z)
        gamma = default_gamma(self.K2_, m=len(self.centers_), energy=self.energy_, dt=dt)
        return gamma * self._lag_share(robot, gamma, dt)

    def _lag_share(self, robot, gamma: np.ndarray, dt: float, K1=None, K2=None) -> float:
        """The share of the rule's ``Gamma`` that the loop's lag leaves the learning
        (:func:`rbfnn.defaults.learning_step`) under the gains ``K1``, ``K2`` (default: the
        controller's); 1 on the ideal loop."""
        if self.lag_ is None:
            return 1.0
        K1 = self.K1_ if K1 is None else K1
        K2 = self.K2_ if K2 is None else K2
        step = float(np.max(gamma / K2)) * dt * self.energy_[1]
        capped = learning_step(robot, self.trajectory_, K1, K2, dt, self.lag_, step)
        return capped / step if step > 0 else 1.0

    @property
    def feature_bytes(self) -> int:
        """Bytes of one tick's precomputed features (``m`` doubles), once set up."""
        return 8 * self.rbf_.m if hasattr(self, "rbf_") else 0

    def reset(self) -> None:
        # Fortran order lets BLAS dger update W in place.
        if self._knowledge is not None:
            self.weights_ = np.asfortranarray(self._knowledge.weights_mean.copy())
        else:
            self.weights_ = np.full((self.rbf_.m, self.robot_.nv), self.initial_weight, order="F")
        self.switched_ = np.zeros(self.robot_.nv, dtype=np.int64)
        self.law_.reset(self.weights_)

    # --------------------------------------------------------------------------- per tick
    def features(self, t, q_d, v_d, a_d):
        """``S(Z_d)`` for each tick: shape (K, m)."""
        return self.rbf_(network_input(q_d, v_d, a_d))

    def step(self, e, de, q, v, feat):
        e2, fb = pd_feedback(e, de, self.K1_, self.K2_)
        if self.guarded_:
            e2 = self.learning_error(e2, e, de)
        return fb, self.learn(e2, feat)

    def __call__(self, t, q, v, q_d, v_d, a_d):
        # The real-time path: one Gaussian layer evaluation, no chunk machinery.
        robot = self.robot_
        q_d = np.asarray(q_d, dtype=float)
        S = self.rbf_(network_input(q_d, v_d, a_d))
        e = robot.difference(q, robot.configuration(q_d))
        fb, ff = self.step(e, np.asarray(v_d) - v, q, v, S)
        return fb + ff

    def learn(self, e2: np.ndarray, S: np.ndarray) -> np.ndarray:
        """The network's output ``W^T S`` (nv,), then one step of the learning law.

        Parameters
        ----------
        e2 : numpy.ndarray, shape (nv,)
            Composite error ``e1' + K1 e1``.
        S : numpy.ndarray, shape (m,)
            ``S(Z_d)`` of this tick.

        Returns
        -------
        numpy.ndarray, shape (nv,)
            The feedforward torque from the weights before this step's update, N m.
        """
        return self.law_.step(self.weights_, S, e2, self.switched_)

    def set_weights(self, W: ArrayLike) -> None:
        """Replace the weights (m, nv), e.g. to warm-start from a previous run."""
        W = np.asarray(W, dtype=float)
        if W.shape != self.weights_.shape:
            raise ParameterError(
                f"RBFNN weights must have shape {self.weights_.shape}. Got {W.shape} instead."
            )
        self.weights_ = np.asfortranarray(W.copy())
        self.law_.reset(self.weights_)

    def output(self, Z: ArrayLike) -> np.ndarray:
        """The network's feedforward ``W^T S(Z)`` for inputs ``Z`` (K, 3n) -> (K, nv), N m."""
        return self.rbf_(Z) @ self.weights_

    def state(self) -> dict[str, np.ndarray]:
        return {"weights": self.weights_.copy(), "switched": self.switched_.copy()}

    def plan_retune(self, K1, K2, model):
        """The rule's rate on the new gains, and the share of it the loop's lag leaves (the
        lag's check takes tenths of a second)."""
        if not (_is_auto(self.gamma) and self.gamma_rate is None and hasattr(self, "energy_")):
            return {}
        K1, K2 = np.array(K1, dtype=float), np.array(K2, dtype=float)
        rule = default_gamma(K2, m=self.rbf_.m, energy=self.energy_, dt=self.dt_)
        return {"rule": rule * self._lag_share(model, rule, self.dt_, K1, K2)}

    def _retuned(self, old_K2, model, plan):
        # Gamma = rho K2 (the rule's rho, or the user's gamma_rate): each joint keeps its pace.
        if _is_auto(self.gamma):
            self.gamma_ = self.gamma_ * (self.K2_ / old_K2)
            if "rule" in plan:
                # The lag's check again, on the arm the response shows, from the rule's rate.
                self.gamma_ = np.minimum(self.gamma_, plan["rule"])
            self.law_ = SwitchingDelta(self.gamma_, self.delta0, self.w0_, self.dt_)
            self.law_.reset(self.weights_)

    def restore_learning(self, state: dict[str, np.ndarray], joints: list[int]) -> None:
        """Restore the weight columns of ``joints`` to those of ``state`` (:meth:`state`)."""
        W = self.weights_.copy(order="F")
        W[:, joints] = state["weights"][:, joints]
        self.set_weights(W)

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore ``"weights"`` (m, nv) and ``"switched"`` (nv,) (either or both)."""
        check_state_keys("RBFNN", state, ("weights", "switched"))
        if "weights" in state:
            self.set_weights(state_array("RBFNN", "weights", state["weights"], self.weights_.shape))
        if "switched" in state:
            sw = state_array("RBFNN", "switched", state["switched"], self.switched_.shape)
            self.switched_ = sw.astype(np.int64)

    def pd_terms(self) -> PDTerms:
        # Features that are RBFNN's own may be evaluated for several runs in one product.
        own = type(self).features is RBFNN.features
        net = NetworkTerms(self.law_, self.rbf_.m, self.rbf_ if own else None, self.learn)
        return PDTerms(self.K1_, self.K2_, network=net)

    def knowledge(self, result: Result, metrics: dict | None = None) -> Knowledge:
        """What this network learned in ``result`` (its run), to save or to start from.

        Parameters
        ----------
        result : Result
            The run (its weight snapshots give ``W_bar``, the mean over its last period).
        metrics : dict, optional
            The run's metrics, stored with it.
        """
        return Knowledge.from_run(self, result, metrics)

    def params(self) -> dict[str, Any]:
        out = super().params()
        if not isinstance(self.centers, str):
            out["centers"] = f"array {self.centers.shape}"
        if isinstance(self.start_from, Knowledge):
            known = self.start_from
            out["start_from"] = f"Knowledge({known.robot.get('name')}, m={known.m})"
        if hasattr(self, "sigma_"):
            out["sigma_"] = self.sigma_
            out["m_"] = int(self.rbf_.m)
            out["gamma_"] = self.gamma_.tolist()
            out["w0_"] = self.w0_
        if hasattr(self, "capacity_"):
            out["predicted_floor_"] = self.capacity_.floor.tolist()
        if isinstance(self.lattice_levels, np.ndarray):
            out["lattice_levels"] = fmt(self.lattice_levels)
        return out


class FrozenRBFNN(RBFNN):
    """A learned network as a constant feedforward: ``tau = K2 e2 + W_bar^T S(Z_d)``.

    The nodes, width and ``W_bar`` of ``start_from`` (a :class:`~rbfnn.controllers.knowledge.
    Knowledge` or its file), and no learning: this is :class:`RBFNN` with a zero learning rate,
    started from ``W_bar``.

    Parameters
    ----------
    K1, K2 : see :class:`~rbfnn.controllers.base.PDController`
    start_from : Knowledge or path
        What to use (required).
    weights : deprecated
        The former name of ``start_from``.
    """

    name = "rbfnn-frozen"
    learns = False

    def __init__(
        self,
        K1: Any = "auto",
        K2: Any = "auto",
        *,
        start_from: Any = None,
        weights: Any = DEPRECATED,
    ) -> None:
        owner = type(self).__name__
        start_from = renamed(owner, "weights", weights, "start_from", start_from, None)
        if start_from is None:
            raise ParameterError(
                "FrozenRBFNN needs the 'start_from' parameter: a Knowledge or the path of a "
                "weights.npz (rbfnn run --weights FILE)."
            )
        super().__init__(K1, K2, start_from=start_from, gamma=0.0)
