"""The calling convention every controller follows.

A controller is set up once for a robot, a trajectory and a control period, then stepped once
per control tick. What depends only on the reference (the RBF features ``S(Z_d)``, an RNEA
feedforward at the desired state) is computed ahead of the loop in vectorised chunks by
:meth:`Controller.features`; :meth:`Controller.step` then does the per-tick work.

Parameters are plain attributes set in ``__init__`` and validated there; what a controller learns
or accumulates ends in an underscore (``weights_``, ``integral_``) and :meth:`Controller.reset`
clears it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..sampled_loop import LoopLag
from ..validation import as_gain, check_positive_scalar, fmt
from .law import pd_feedback

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

    from ..rbf import GaussianRBF
    from .law import SwitchingDelta

__all__ = ["Controller", "PDController", "PDTerms", "NetworkTerms"]


@dataclass(frozen=True)
class NetworkTerms:
    """The network part of a PD-family controller: ``tau_ff += W^T S`` with a learning law.

    Attributes
    ----------
    law : SwitchingDelta
        The learning law and its constants.
    m : int
        Number of hidden nodes.
    rbf : GaussianRBF or None
        The Gaussian layer when the controller's features are ``rbf(Z_d)``, so that a batch may
        evaluate several runs' layers in one product; None when the features are the
        controller's own.
    learn : callable
        ``learn(e2, S) -> W^T S``: the output and one step of ``law`` on the controller's own
        weights, for a network that a batch steps alone.
    """

    law: SwitchingDelta
    m: int
    rbf: GaussianRBF | None
    learn: Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class PDTerms:
    """What a PD-family controller computes, declared so that a batch can step it vectorised.

    The controller's :meth:`Controller.step` is ``tau_fb = K2 e2`` with ``e2 = e1' + K1 e1``,
    and ``tau_ff`` the sum of the parts it has:

    - ``feedforward``: its features row, a torque (nv,) computed ahead (MBFF);
    - ``KI``: ``KI * I`` with ``I = sum_{j<k} e2_j dt``, its state ``"integral"`` (PID);
    - ``network``: ``W^T S`` from its state ``"weights"`` (m, nv) and its features ``S``
      (m,), with ``network.law`` updating the weights and the state ``"switched"`` (RBFNN).

    A batch then reads the starting state with :meth:`Controller.state` and writes the end
    state back with :meth:`Controller.set_state`.

    Attributes
    ----------
    K1, K2 : numpy.ndarray, shape (nv,)
        1/s and N m s/rad.
    feedforward : bool
    KI : numpy.ndarray, shape (nv,), or None
        N m/rad per s.
    network : NetworkTerms or None
    """

    K1: np.ndarray
    K2: np.ndarray
    feedforward: bool = False
    KI: np.ndarray | None = None
    network: NetworkTerms | None = None


class Controller:
    """Base class: the calling convention of all controllers.

    Subclasses implement :meth:`_setup`, :meth:`reset`, :meth:`features` and :meth:`step`.

    Attributes
    ----------
    robot_ : Robot
        The robot the controller was set up for (its nominal model, for model-based ones).
    trajectory_ : PeriodicTrajectory
    dt_ : float
        Control period in s.
    lag_ : rbfnn.sampled_loop.LoopLag or None
        The delays and velocity estimate of the loop it was set up for; None for the ideal
        loop.
    friction_ : numpy.ndarray, shape (nv,), or None
        The plant's dry friction it was set up for, N m; None for none.
    """

    name = "controller"
    #: The loop's lag given to :meth:`setup` (None: the ideal loop).
    lag_: LoopLag | None = None
    #: The plant's dry friction given to :meth:`setup` (None: none).
    friction_: np.ndarray | None = None
    #: Set-up attributes (arrays) that params() reports once they exist.
    _resolved: tuple[str, ...] = ()

    def setup(
        self,
        robot: Robot,
        trajectory: PeriodicTrajectory,
        dt: float,
        *,
        lag: LoopLag | None = None,
        friction: ArrayLike | None = None,
    ) -> Controller:
        """Bind the controller to a robot, a reference and a control period, then reset it.

        Parameters
        ----------
        robot : Robot
            The robot the controller drives (model-based controllers use their own nominal
            model when one was given).
        trajectory : PeriodicTrajectory
            The reference, with ``trajectory.n == robot.nv``.
        dt : float
            Control period in s.
        lag : rbfnn.sampled_loop.LoopLag, optional
            The delays and velocity estimate of the loop the controller will run in (the
            engine passes :func:`rbfnn.engine.loop_lag` of a run's sensing and actuation);
            the default gains keep that loop stable. None: the ideal loop.
        friction : array_like, shape (nv,), optional
            The dry friction on each joint that the arm's description declares, N m (the
            engine passes :attr:`rbfnn.Plant.dry_friction`). Only rules that shape a
            controller use it (an RBFNN's node count, :func:`rbfnn.defaults.auto_nodes`); no
            controller adds it to its torque. None: none.

        Returns
        -------
        Controller
            ``self``.
        """
        if trajectory.n != robot.nv:
            raise ParameterError(
                f"The trajectory has {trajectory.n} joints but the robot {robot.name!r} has "
                f"nv = {robot.nv}; expected one reference per joint."
            )
        if lag is not None and not isinstance(lag, LoopLag):
            raise ParameterError(
                f"The 'lag' parameter of {type(self).__name__}.setup must be a LoopLag or None. "
                f"Got {type(lag).__name__} instead."
            )
        self.robot_ = robot
        self.trajectory_ = trajectory
        self.dt_ = check_positive_scalar(dt, "dt", type(self).__name__)
        self.lag_ = None if lag is None or lag.ideal else lag
        self.friction_ = None
        if friction is not None:
            dry = as_gain(friction, "friction", f"{type(self).__name__}.setup", robot.nv,
                          allow_zero=True)  # fmt: skip
            self.friction_ = dry if dry.any() else None
        self._setup(robot, trajectory, self.dt_)
        self.reset()
        return self

    def _setup(self, robot: Robot, trajectory: PeriodicTrajectory, dt: float) -> None:
        """Size gains and state for ``robot``."""

    def reset(self) -> None:
        """Forget what was learned or accumulated."""

    def features(
        self, t: np.ndarray, q_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray
    ) -> np.ndarray | None:
        """What the controller needs per tick that depends only on the reference.

        Parameters
        ----------
        t : numpy.ndarray, shape (K,)
            Tick times in s.
        q_d, v_d, a_d : numpy.ndarray, shape (K, nv)
            Desired joint coordinates, velocities and accelerations.

        Returns
        -------
        numpy.ndarray, shape (K, F), or None
            Row ``k`` is passed to :meth:`step` at tick ``k``.
        """
        return None

    def step(
        self, e: np.ndarray, de: np.ndarray, q: np.ndarray, v: np.ndarray, feat: Any
    ) -> tuple[np.ndarray, np.ndarray]:
        """One control tick.

        Parameters
        ----------
        e : numpy.ndarray, shape (nv,)
            Position error ``e1 = q_d - q`` (``pin.difference(q, q_d)``), rad.
        de : numpy.ndarray, shape (nv,)
            Velocity error ``q'_d - q'``, rad/s.
        q, v : numpy.ndarray, shapes (nq,), (nv,)
            Measured state.
        feat : numpy.ndarray, shape (F,), or None
            This tick's row of :meth:`features`.

        Returns
        -------
        tau_fb, tau_ff : numpy.ndarray, shape (nv,)
            Feedback and feedforward torques (N m); the command is their sum.
        """
        raise NotImplementedError

    def __call__(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        q_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
    ) -> np.ndarray:
        """One tick from raw signals: the convenient form for a user's own loop or hardware.

        ``q_d`` are joint coordinates (nv,); the error is taken on the configuration manifold.

        Returns
        -------
        numpy.ndarray, shape (nv,)
            Torque command, N m.
        """
        robot = self.robot_
        q_d = np.asarray(q_d, dtype=float)
        e = robot.difference(q, robot.configuration(q_d))
        feat = self.features(np.array([t]), q_d[None], np.asarray(v_d)[None], np.asarray(a_d)[None])
        fb, ff = self.step(e, np.asarray(v_d) - v, q, v, None if feat is None else feat[0])
        return fb + ff

    def params(self) -> dict[str, Any]:
        """JSON-able settings, for results and reports."""
        out: dict[str, Any] = {"controller": self.name}
        for k, val in vars(self).items():
            if k.startswith("_") or k.endswith("_"):
                continue
            if isinstance(val, np.ndarray):
                val = val.tolist()
            if isinstance(val, (int, float, str, bool, list, type(None))):
                out[k] = val
        for k in self._resolved:  # once set up, what "auto" and scalars resolved to
            if hasattr(self, k):
                out[k] = getattr(self, k).tolist()
        return out

    def state(self) -> dict[str, np.ndarray]:
        """What the controller has learned, as arrays (:meth:`set_state` takes them back)."""
        return {}

    def snapshot(self) -> dict[str, np.ndarray]:
        """What a run records of the learned state every so often, into ``Result.extras``:
        :meth:`state`, unless that is too large to record many times."""
        return self.state()

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore learned state as :meth:`state` gives it (any subset of its keys).

        Raises
        ------
        rbfnn.errors.ParameterError
            A key the controller does not have.
        """
        if state:
            raise ParameterError(
                f"{type(self).__name__} has no learned state; got {', '.join(map(repr, state))}."
            )

    def pd_terms(self) -> PDTerms | None:
        """How a batch may step this controller with the vectorised PD-family kernel.

        None (the default) means the batch calls :meth:`step` once per run. A class that
        returns terms must define :meth:`step` in the same class body, so that a subclass with
        its own :meth:`step` is never stepped by terms that do not describe it.
        """
        return None

    @property
    def feature_bytes(self) -> int:
        """Bytes of one tick's row of :meth:`features` (0 when it has none or is small)."""
        return 0

    def __repr__(self) -> str:
        shown = {k: v for k, v in self.params().items() if k != "controller"}
        body = ", ".join(
            f"{k}={v!r}" for k, v in shown.items() if not isinstance(v, list) or len(v) < 8
        )
        return f"{type(self).__name__}({body})"


class PDController(Controller):
    """Shared part of the PD-family: ``e2 = e1' + K1 e1`` and the feedback ``K2 e2``.

    Parameters
    ----------
    K1 : float, array_like of shape (nv,), or "auto"
        1/s; the paper's ``K1`` (``Lambda`` of its scripts). ``"auto"``: see
        :func:`rbfnn.defaults.default_gains`.
    K2 : float, array_like of shape (nv,), or "auto"
        N m s/rad; the paper's ``K2``. ``"auto"``: scaled by the arm's inertia along the
        trajectory, lowered where the sampled loop needs it and raised where gravity's
        stiffness needs it, see :func:`rbfnn.defaults.default_gains`.
    """

    name = "pd"
    _resolved = ("K1_", "K2_")
    #: Whether it learns from its error (the learning guard, :mod:`.guard`, watches those).
    learns = False
    #: Whether the learning guard may act on it (a learning controller's ``guard`` parameter).
    guard = True
    #: Whether the guard has acted on it: its learning error is then
    #: ``learn_scale_ * (e1' + lam_ e1)`` (:meth:`learning_error`), and a batch steps it alone.
    guarded_ = False

    def __init__(self, K1: Any = "auto", K2: Any = "auto") -> None:
        owner = type(self).__name__
        for name, val in (("K1", K1), ("K2", K2)):
            if not _is_auto(val):
                as_gain(val, name, owner)  # fail early, with the parameter's name
        self.K1 = K1
        self.K2 = K2

    def _setup(self, robot: Robot, trajectory: PeriodicTrajectory, dt: float) -> None:
        from ..defaults import default_gains

        owner = type(self).__name__
        auto = None
        if _is_auto(self.K1) or _is_auto(self.K2):
            auto = default_gains(robot, trajectory, dt, lag=self.lag_)
        self.K1_ = auto[0] if _is_auto(self.K1) else as_gain(self.K1, "K1", owner, robot.nv)
        self.K2_ = auto[1] if _is_auto(self.K2) else as_gain(self.K2, "K2", owner, robot.nv)
        # PD's feedforward: one read-only zero vector, not a fresh one every tick.
        self._no_ff = np.zeros(robot.nv)
        self._no_ff.flags.writeable = False
        #: The learning corner and the learning rate's factor per joint, as the learning guard
        #: leaves them (:mod:`.guard`): the paper's ``e2`` (``K1``) and 1 until it acts.
        self.lam_ = np.array(self.K1_, dtype=float)
        self.learn_scale_ = np.ones(robot.nv)
        self.guarded_ = False

    def learning_error(self, e2: np.ndarray, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """The error a learning controller learns from: ``e2``, or once the learning guard has
        acted, ``learn_scale_ * (de + lam_ e)`` (:mod:`.guard`), rad/s, shape (nv,)."""
        if not self.guarded_:
            return e2
        return self.learn_scale_ * (de + self.lam_ * e)

    def retune(self, K1: np.ndarray, K2: np.ndarray, model: Robot, plan: Any = None) -> None:
        """Take the gains ``K1``, ``K2`` (nv,) that the default rules give ``model``, the arm as
        the loop's measured response shows it (the learning guard, :mod:`.guard`); the
        learning corner follows ``K1`` and a learning controller keeps its pace
        (:meth:`_retuned`). ``plan``: :meth:`plan_retune` of the same arguments, computed
        beforehand (None: computed here)."""
        if plan is None:
            plan = self.plan_retune(K1, K2, model)
        old = self.K2_
        self.K1_ = np.array(K1, dtype=float)
        self.K2_ = np.array(K2, dtype=float)
        self.lam_ = self.K1_.copy()
        self._retuned(old, model, plan)

    def plan_retune(self, K1: np.ndarray, K2: np.ndarray, model: Robot) -> Any:
        """What :meth:`retune` to these gains needs that takes long to compute, computed
        without changing the controller: a wall-clock loop's guard runs it outside the lock
        its tick holds (:mod:`rbfnn.realtime.watch`). Nothing here."""
        return {}

    def _retuned(self, old_K2: np.ndarray, model: Robot, plan: Any) -> None:
        """What follows the gains when :meth:`retune` changed them (nothing here)."""

    def restore_learning(self, state: dict[str, np.ndarray], joints: list[int]) -> None:
        """Restore what was learned to ``state`` (:meth:`state`) on ``joints``; here, where the
        learned state is not split by joint, all of it (the learning guard, :mod:`.guard`)."""
        self.set_state(state)

    def step(self, e, de, q, v, feat):
        return pd_feedback(e, de, self.K1_, self.K2_)[1], self._no_ff

    def pd_terms(self) -> PDTerms:
        return PDTerms(self.K1_, self.K2_)


def check_model(model: Any, owner: str) -> Any:
    """Validate a model-based controller's ``model`` parameter: a Robot or None.

    Raises
    ------
    rbfnn.errors.ParameterError
        Anything else (e.g. a name given on the command line); the message says how to get a
        wrong nominal model instead.
    """
    from rbfnn.robots import Robot

    if model is None or isinstance(model, Robot):
        return model
    raise ParameterError(
        f"The 'model' parameter of {owner} must be a Robot (the nominal model, e.g. "
        f"robot.scaled(1.2)) or None for the robot itself. Got {fmt(model)} instead; in an "
        "experiment or on the command line, set the nominal model with nominal_scale, "
        "nominal_spread and nominal_seed (--nominal-scale ...)."
    )


def check_state_keys(owner: str, state: dict[str, Any], names: tuple[str, ...]) -> None:
    """Refuse a ``set_state`` key that is not one of the controller's state ``names``."""
    extra = sorted(set(state) - set(names))
    if extra:
        raise ParameterError(
            f"{owner}'s learned state is {', '.join(map(repr, names))}; got "
            f"{', '.join(map(repr, extra))}."
        )


def check_learning_rate(gamma: Any, gamma_rate: Any, owner: str) -> tuple[Any, float | None]:
    """A learning rate ``gamma`` (``"auto"`` or positive gains) and the ``gamma_rate`` that
    scales its default rule (only with ``"auto"``), validated."""
    if not _is_auto(gamma):
        as_gain(gamma, "gamma", owner, allow_zero=True)  # 0: a network that does not learn
    if gamma_rate is not None:
        gamma_rate = check_positive_scalar(gamma_rate, "gamma_rate", owner)
        if not _is_auto(gamma):
            raise ParameterError(
                f"The 'gamma_rate' parameter of {owner} scales the default rule of "
                f"gamma='auto'; it cannot be combined with gamma = {fmt(gamma)}. Give one."
            )
    return gamma, gamma_rate


def state_array(owner: str, name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A learned-state array given to ``set_state``, checked for its shape.

    Its values are taken as they are: a run that diverged leaves non-finite state, and a batch
    writes that back as the sequential run would have left it.

    Returns
    -------
    numpy.ndarray
        A float copy of ``value`` with shape ``shape``.

    Raises
    ------
    rbfnn.errors.ParameterError
        Not numbers, or another shape.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"The {name!r} state of {owner} must be an array of numbers of shape {shape}. Got "
            f"{fmt(value)} instead."
        ) from None
    if arr.shape != shape:
        raise ParameterError(
            f"The {name!r} state of {owner} must have shape {shape}. Got shape {arr.shape} instead."
        )
    return arr


def _is_auto(x: Any) -> bool:
    """Whether a parameter is the string ``"auto"`` (an array gain is not, and is not compared)."""
    return isinstance(x, str) and x == "auto"


def check_step_output(ctrl: Controller, out: Any, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate what a controller's ``step`` returned (once, on the first tick).

    Parameters
    ----------
    ctrl : Controller
        The controller, named in the error.
    out : object
        What ``ctrl.step`` returned.
    nv : int
        Number of velocity DOF.

    Returns
    -------
    tau_fb, tau_ff : numpy.ndarray, shape (nv,)

    Raises
    ------
    rbfnn.errors.ParameterError
        ``out`` is not two arrays of shape (nv,).
    """
    try:
        fb, ff = out
        fb = np.asarray(fb, dtype=float)
        ff = np.asarray(ff, dtype=float)
    except (TypeError, ValueError):
        fb = ff = None
    if fb is None or fb.shape != (nv,) or ff.shape != (nv,):
        raise ParameterError(
            f"{type(ctrl).__name__}.step must return (tau_fb, tau_ff), two arrays of shape "
            f"({nv},). Got {out!r:.80} instead."
        )
    return fb, ff
