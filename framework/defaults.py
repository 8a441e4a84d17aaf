"""Defaults that work on an arm nobody tuned.

Each rule is a small function, documented here and overridable by passing the parameter
explicitly to the controller (``K1``, ``K2``, ``gamma``, ``w0``, ``sigma``, ``m``). The rules
take what the framework knows before the run: the nominal model's inertia along the desired
trajectory, the control period, and the hidden nodes.

Why these rules (a sketch; the docstrings give the formulas). With ``tau = K2 e2 + ff`` the
composite error obeys ``M(q) e2' = -K2 e2 + (model - ff)``:

- the feedback part is a set of modes that decay at the eigenvalues ``a`` of ``M^-1 K2``; a
  digital controller holding its torque over ``dt`` loses ``a dt`` of a mode's error per tick,
  so ``a dt`` must stay well below 2 (above it the loop is unstable). :func:`default_gains`
  scales ``K2`` with the inertia each joint moves, then lowers the gains of the joints that
  take part in any mode faster than ``a dt = 0.5`` along the whole trajectory;
- the composite error's corner ``K1`` is at most half the slowest feedback mode (unless the
  next rule needs more on a joint): the
  network learns the torque at the desired state, and the ``K1`` terms of the torque it does
  not see must stay small against the feedback (:func:`default_gains`);
- gravity's stiffness ``d RNEA / dq`` takes at most half of the feedback's ``K1 K2`` anywhere
  along the reference: where it would take more (a light link above its joint), the gains of
  the joints involved go up (:func:`default_gains`);
- the adaptation ``W_i' = Gamma_i S e2_i`` then behaves like a gradient flow whose rates are
  ``(Gamma_i / K2_i)`` times the eigenvalues of the period-averaged ``S S^T``;
  :func:`default_gamma` makes ``Gamma`` proportional to ``K2`` so that every joint learns at
  the same rate, whatever its inertia, and scales it with ``m / trace(mean S S^T)`` so that every
  node learns at the same rate, whatever the node count; behind a loop's delays and velocity
  estimate, :func:`learning_step` lowers it where the learned torque, fed back through the
  arm, would ring (a wide lattice);
- the node count follows from the capacity check: ``m="auto"`` takes the fewest nodes, with
  their width, whose predicted floor is below a target (:func:`auto_nodes`,
  :mod:`rbfnn.capacity`);
- the switching delta-modification must not act on weights of the size the task needs, so
  :func:`default_w0` puts its threshold well above them.

The learning guard (:class:`rbfnn.controllers.guard.LearningGuard`). The rules above take the
model's inertia for the arm's. A real arm moves more: its rotors, which no URDF carries, add
``J`` to each joint's inertia, often many times a light wrist's own. Take one joint of true
inertia ``I``, fed the learned torque ``u``: the error obeys ``I e1'' + K2 e1' + K2 K1 e1 = u``,
and the learning error ``eps = e1' + lambda e1`` (``lambda = K1`` is the paper's ``e2``) answers
``u`` through ``G(s) = (s + lambda) / (I s^2 + K2 s + K2 K1)``, whose real part at ``s = i w`` has
the sign of ``lambda K1 K2 + w^2 (K2 - I lambda)``. A gradient law ``W' = Gamma S eps`` lowers
the error at the frequencies where that is positive and pumps it up where it is negative. With
``lambda = K1`` it is positive at every frequency only while ``I <= K2 / K1``: the default gains
leave a factor of ``K2 / (K1 M) >= 2`` for that (``K1`` at most half the slowest feedback
mode), so a true inertia more than twice the model's makes the higher harmonics of
``S(Z_d(t))`` grow, slowly, until the run diverges: the rotor-unknown runs of
``docs/robustness.md``, on the wrists first. A slower learning rate only slows that growth.
What removes it is a smaller ``lambda``: with ``lambda <= K2 / I`` the real part is positive at
every frequency, whatever the rate.

So the guard (:class:`rbfnn.controllers.guard.LearningGuard`) does two things, both on what
the controller measures and commands, never on the plant's true state:

1. **It checks the loop's response.** Every :data:`GUARD_EARLY` s of the first period while some
   joint's rotor is not yet known, at the first period's end and at the first rise (below), at
   most :data:`GUARD_CHECKS` times, it fits each joint's rotor inertia to the positions the
   controller measured and the torques it commanded over those ticks (at most a period), aligned
   by the loop's command delay, as ``rbfnn identify --log`` does, and again with the tool body's
   parameters fitted beside the joints' (a payload is a change of them, and held at the URDF's
   it would pass for rotor); the links-held estimate stands unless the tool fit's residual is
   below :data:`PAYLOAD_SHOWN` of its own, where the data show a payload
   (:mod:`rbfnn.engine.response`). Where the inertia it shows exceeds the model's by more than
   :data:`GUARD_SIGMAS` standard deviations and by :data:`GUARD_SHARE` of the joint's own, and
   breaks the rule above (``K2_i < K1_i (max_t M_ii + J_i)``) that the gains kept on the model,
   the controller's gains become the rules' gains of the arm it shows (:func:`default_gains` on
   the model with that armature; the learning rate keeps its ``rho``, :func:`default_gamma`).
   With gains a user gave, they stay, and the learning corner of those joints drops to ``K2_i /
   (2 I_i)`` instead.
2. **It watches each joint's error period by period.** Where a period's measured MATE rises
   above :data:`GUARD_RISE` times the joint's best period plus :data:`GUARD_NOISE` times the
   measurement's own tick-to-tick scatter, it restores that joint's learning to the state its
   best period started from, and lowers its ``lambda`` to the floor
   :func:`learning_corner_floor`, ``K2_i / (GUARD_RANGE max_t M_ii(q_d(t)))``, at which the
   real part above stays positive for a true inertia up to :data:`GUARD_RANGE` (100) times the
   model's on that joint. Past the floor it divides the joint's corner and learning rate by
   :data:`GUARD_STEP`, at most :data:`GUARD_RATE_STEPS` times, and then, the last resort,
   stops that joint's learning where its best period left it.
3. **It looks for a runaway within a period.** Every :data:`GUARD_EARLY` s, a joint whose
   measured error since the last look exceeds :data:`GUARD_RUNAWAY` times its best period's
   MATE (plus the same noise allowance) takes the next step of 2. at once; a joint acted on
   in the last two periods is not looked at (its error is the transient back to the restored
   learning). A rise of that size
   is no slow pumping of harmonics: an estimate that drifts, such as Slotine-Li's inertias on a
   velocity differenced from encoder counts (the noise enters both ``a_r`` and ``s``, and their
   product biases the inertias upward), crosses into instability within a second and diverges
   before the period ends. Each step restores the best period's learning; the rate steps slow
   such a drift by :data:`GUARD_STEP` each, and the last step stops it.

The guarantee: with a true inertia up to :data:`GUARD_RANGE` times the model's on any joint,
the learning error stays in phase with the learned torque once the guard has acted (by the
gains of 1., or the corner of 2.), and no joint's error stays above ``GUARD_RISE`` times its
best period for longer than the periods the guard needs to act; past every step of the
ladder, a joint keeps the learning its best period started from. On the ideal loop with the
model's inertia the response shows no rotor to speak of and the error never rises so: the
guard never acts, and every table of an ideal run is what the paper's law gives.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np

from rbfnn.trajectories.sampling import reference_torques, sample_period

from .capacity import Capacity, capacity, fit_samples
from .errors import ParameterError
from .nodes import default_sigma, kmeans_centers
from .rbf import GaussianRBF
from .sampled_loop import LoopLag, loop_matrix, spectral_radius, zoh_step

if TYPE_CHECKING:
    from collections.abc import Callable

    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

__all__ = [
    "DEFAULT_M",
    "AUTO_M",
    "auto_nodes",
    "best_width",
    "WIDTH_SWEEP",
    "AUTO_WIDTHS",
    "WIDTH_GAIN",
    "floor_target",
    "capacity",
    "default_gains",
    "closed_loop_rate",
    "default_gamma",
    "slowest_mode",
    "feature_energy",
    "default_rate",
    "learning_step",
    "NODE_RATE",
    "default_w0",
    "default_sigma",
    "default_ctc_gains",
    "default_adaptation",
    "adaptation_excitation",
    "feedback_rate",
    "LAG_STEPS",
    "GUARD_RISE",
    "GUARD_RUNAWAY",
    "GUARD_NOISE",
    "GUARD_RANGE",
    "GUARD_STEP",
    "GUARD_RATE_STEPS",
    "GUARD_SIGMAS",
    "GUARD_SHARE",
    "GUARD_EARLY",
    "GUARD_CHECKS",
    "learning_corner_floor",
    "peak_inertia",
]

#: The fewest K-means nodes ``m="auto"`` gives: the desired trajectory is a closed curve in
#: 3n-D for any n, and 40 nodes fit a two- or three-harmonic reference's torque on most arms to
#: within what the 1 kHz feedback leaves (the paper's single-harmonic reference needed 20).
#: Also the node count of places that need a number without a reference to check it on.
DEFAULT_M = 40
#: The node counts ``m="auto"`` tries, fewest first (:func:`auto_nodes`).
AUTO_M = (40, 60, 80, 120, 160, 240)
#: The cost cap of ``m="auto"``: at most this many products ``m * 3 nv`` in the Gaussian layer
#: (160 nodes on a 7-joint arm). On Panda a controller call's median is 11 to 16 us from 40 to
#: 160 nodes (``benchmarks/learning.py`` measures it): the call's Python overhead, not the
#: layer, sets it. ``DEFAULT_M`` is always allowed.
AUTO_BUDGET = 160 * 21
#: The widths ``m="auto"`` checks at each node count, as multiples of the spacing rule
#: (:func:`rbfnn.nodes.default_sigma`).
AUTO_WIDTHS = (0.75, 1.0, 1.5)
#: Another width replaces the spacing rule only where its predicted floor is this many times
#: lower. The measured MATE is 0.9 to 3.3 times the predicted floor on the arms of
#: docs/arms.md, so a smaller predicted gain is within the prediction's error: on the paper
#: arm, 1.5 times the rule predicted a 2.2 times lower floor and measured 1.2 times higher.
WIDTH_GAIN = 3.0
#: The floor ``m="auto"`` aims for on joint ``i``: ``FLOOR_FRACTION`` of its reference's
#: half-excursion, at most ``FLOOR_CAP`` rad (m), after ``FLOOR_HORIZON`` s of learning.
FLOOR_FRACTION, FLOOR_CAP, FLOOR_HORIZON = 5e-3, 2.5e-4, 300.0


def _inertias(robot: Robot, trajectory: PeriodicTrajectory, samples: int) -> list[np.ndarray]:
    q, _, _ = sample_period(trajectory, samples)
    return [robot.mass_matrix(c) for c in robot.configuration(q)]


def _modes(inv: list[np.ndarray], K2: np.ndarray) -> list[np.ndarray]:
    """The decay rates of ``K2 e2`` at each inverse inertia ``inv``, ascending, 1/s."""
    k = np.sqrt(np.asarray(K2, dtype=float))
    # eig(M^-1 K2) = eig(K2^1/2 M^-1 K2^1/2), a symmetric matrix.
    return [np.linalg.eigvalsh(Mi * k[:, None] * k[None, :]) for Mi in inv]


def _feedback_modes(
    robot: Robot, trajectory: PeriodicTrajectory, K2: np.ndarray, samples: int
) -> list[np.ndarray]:
    """The decay rates of ``K2 e2`` at each sample of the trajectory, ascending, 1/s."""
    return _modes([np.linalg.inv(M) for M in _inertias(robot, trajectory, samples)], K2)


def closed_loop_rate(
    robot: Robot, trajectory: PeriodicTrajectory, K2: np.ndarray, *, samples: int = 64
) -> float:
    """Fastest decay rate of the feedback ``K2 e2`` along the trajectory, 1/s.

    ``max_t lambda_max(M(q_d(t))^-1 diag(K2))``: times ``dt``, the share of that mode's
    error a sampled controller removes in one tick.

    Parameters
    ----------
    robot : Robot
    trajectory : PeriodicTrajectory
    K2 : numpy.ndarray, shape (nv,)
        N m s/rad.
    samples : int
        Points per period.

    Returns
    -------
    float
    """
    return max(float(w[-1]) for w in _feedback_modes(robot, trajectory, K2, samples))


def slowest_mode(
    robot: Robot, trajectory: PeriodicTrajectory, K2: np.ndarray, *, samples: int = 64
) -> float:
    """Slowest decay rate of the feedback ``K2 e2`` along the trajectory, 1/s:
    ``min_t lambda_min(M(q_d(t))^-1 diag(K2))`` (compare :func:`closed_loop_rate`)."""
    return min(float(w[0]) for w in _feedback_modes(robot, trajectory, K2, samples))


def default_gains(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    dt: float,
    *,
    bandwidth: float = 50.0,
    k1: float = 10.0,
    stability: float = 0.5,
    sliding: float = 0.5,
    stiffness: float = 0.5,
    samples: int = 64,
    lag: LoopLag | None = None,
    gain_margin: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Default ``K1`` and ``K2`` from the arm's inertia and stiffness along the trajectory.

    - ``K2_i = bandwidth * max_t M_ii(q_d(t))`` to start with: each joint's gain is
      proportional to the largest inertia it moves along the reference, so that every joint's
      error decays at about the same rate ``bandwidth``;
    - then the sampled-loop cap. The inertia couples the joints, and on arms with nearly
      aligned axes (a spherical shoulder, a long chain) some mode of ``M^-1 K2`` is many times
      faster than ``bandwidth``. While the fastest mode along the trajectory has ``a dt >
      stability``, the gains are lowered where that mode lives: with ``u`` its unit
      eigenvector (of ``K2^1/2 M^-1 K2^1/2``, at the worst point of the trajectory),
      ``K2_i <- K2_i * (stability / (a dt))^(u_i^2 / max_j u_j^2)``. Joints outside the fast
      mode keep their bandwidth; with ``stability = 0.5`` no sampled mode overshoots (the loop
      is unstable beyond ``a dt = 2``);
    - ``K1 = min(k1, 0.05 / dt, sliding * a_min)`` 1/s on every joint, the corner frequency of
      ``e2 = e1' + K1 e1``, with ``a_min`` the slowest feedback mode along the trajectory
      (the smallest eigenvalue of ``M^-1 K2``, after the cap). The torque an RBFNN must learn
      is ``M(q) (q''_d + K1 e1') + C (q'_d + K1 e1) + g``, and its input ``Z_d`` does not
      carry the ``K1`` terms: they are a disturbance of size ``M K1 e1'`` against the
      feedback's ``K2 e2``, small only while ``K1`` stays below the feedback's modes. Where
      coupling makes a mode slow (about 4 1/s on a 64-joint chain, against the usual 10 to
      50), a ``K1`` of 10 let the learned error creep back up; at half the slowest mode it
      falls steadily;
    - then the static stiffness. Linearized about the reference, the error obeys
      ``M e1'' + (K2 + D) e1' + (K1 K2 + H) e1 = 0`` with ``H = d RNEA / dq`` at the desired
      state (:meth:`~rbfnn.robots.Robot.rnea_stiffness`): where gravity pulls a light link
      away from its reference (``H`` negative, a link above its joint), it eats the feedback's
      stiffness ``K1 K2``, and past it the loop has no restoring force. A 20 g servo link's
      ``g / l`` is about 500 1/s^2, above ``K1 a`` = 375 at ``K1`` = 7.5 and ``a`` = 50.
      While ``lambda_min(K^-1/2 (K + sym H) K^-1/2) < stiffness`` (``K = K1 K2``) at some
      point of the reference, the gains of the joints in that direction ``u`` go up,
      ``K2_i <- K2_i * f^(u_i^2 / max_j u_j^2)`` with ``f = (1 - lambda) / (1 - stiffness)``
      (at most 4 at a time), as long as the sampled-loop cap allows it (``K1`` follows the
      new slowest mode); past the cap, the ``K1`` of those joints goes up by ``f`` instead,
      each at most ``0.05 / dt`` and half its own rate ``K2_i / max_t M_ii`` (with the ``K2``
      of the inertia rule and the cap), so ``K1`` then
      differs between joints. With ``stiffness = 0.5`` gravity takes at most
      half of the feedback's stiffness; every registered arm has at least 0.48 with the
      inertia rule alone, and a hobby-servo arm and an arm of mixed axes have -0.17 and -0.42.
      Where neither gain can go up further, the rule stops short of ``stiffness`` (after at
      most 50 steps); a faster control rate leaves more room;
    - then, on a loop with delays or an estimated velocity (``lag``), the loop's own
      eigenvalues. Delays and a velocity filter cost phase, the fast modes first, so ``a dt =
      stability`` may be unstable there (an SO-101 wrist behind the hobby profile's 20 Hz
      filter and two ticks rings at 35 Hz). :func:`rbfnn.sampled_loop.loop_matrix` steps the
      loop linearized at each sample of the reference; while it is unstable at ``K2`` or at
      ``gain_margin * K2`` somewhere (a gain margin of 2, 6 dB, the textbook's), the
      sampled-loop limit is lowered by a fifth and the rules above run again (at most
      :data:`LAG_STEPS` times; past it the gains whose loop is the least unstable are kept,
      with a warning). The ideal loop (no ``lag``) skips this step, so its gains stay
      exactly what the rules above give.

    Parameters
    ----------
    robot : Robot
        The nominal model (the controller's).
    trajectory : PeriodicTrajectory
    dt : float
        Control period, s.
    bandwidth : float
        Decay rate of each joint's error before the cap, 1/s.
    k1 : float
        ``K1`` before the cap, 1/s.
    stability : float
        Largest ``a dt`` allowed for the fastest feedback mode.
    sliding : float
        Largest ``K1`` as a share of the slowest feedback mode.
    stiffness : float
        Smallest share of the feedback's static stiffness left after ``H``.
    samples : int
        Points per period at which ``M(q_d(t))`` and ``H`` are evaluated.
    lag : LoopLag, optional
        The loop's delays and velocity estimate (from :func:`rbfnn.engine.loop_lag`); None
        for the ideal loop.
    gain_margin : float
        The factor on ``K2`` at which the loop behind ``lag`` must still be stable.

    Returns
    -------
    K1, K2 : numpy.ndarray, shape (nv,)
        In 1/s and N m s/rad.
    """
    if not -np.inf <= stiffness < 1.0:
        raise ParameterError(
            f"The 'stiffness' parameter of default_gains must be below 1 (the share of the "
            f"feedback's stiffness left after gravity's). Got {stiffness!r} instead."
        )
    Ms = _inertias(robot, trajectory, samples)
    inv = [np.linalg.inv(M) for M in Ms]
    peak_inertia = np.max([np.diag(M) for M in Ms], axis=0)
    H = _symmetric_stiffness(robot, trajectory, samples)

    def gains(limit: float) -> tuple[np.ndarray, np.ndarray]:
        K2 = _sampled_loop_cap(bandwidth * peak_inertia, inv, limit)

        def k1_cap(K2: np.ndarray) -> float:  # the K1 rule above, at these K2
            return min(k1, 0.05 / dt, sliding * min(float(w[0]) for w in _modes(inv, K2)))

        K1 = np.full(robot.nv, k1_cap(K2))
        # Each joint's K1 may rise to 0.05 / dt and half its own feedback rate before this rule.
        top = np.minimum(0.05 / dt, sliding * (K2 / peak_inertia))
        return _stiffness_rule(K1, K2, H, inv, limit, stiffness, top, k1_cap)

    if lag is None or lag.ideal:
        return gains(stability / dt)
    return _lag_rule(gains, stability / dt, Ms, H, dt, lag, gain_margin)


#: The most times :func:`default_gains` lowers its sampled-loop limit for a loop's lag.
LAG_STEPS = 30

#: The learning guard acts on a joint whose period's measured MATE exceeds this many times its
#: best period's (plus the noise allowance :data:`GUARD_NOISE`).
GUARD_RISE = 2.0
#: Within a period, every :data:`GUARD_EARLY` s, the guard acts at once on a joint whose
#: measured error since its last look exceeds this many times its best period's MATE (plus
#: the noise allowance): a runaway, which would diverge before the period ends.
GUARD_RUNAWAY = 10.0
#: ... and this many times the RMS of the measured error's tick-to-tick change over the period:
#: an encoder's quantization and a sensor's noise, which no learning removes.
GUARD_NOISE = 3.0
#: The range of true inertia the guard's floor is made for: up to this many times the model's,
#: on any joint (:func:`learning_corner_floor`).
GUARD_RANGE = 100.0
#: The factor by which the guard lowers a joint's learning corner, then its learning rate.
GUARD_STEP = 4.0
#: How many times the guard lowers a joint's learning rate before it stops its learning.
GUARD_RATE_STEPS = 3
#: A rotor inertia the loop's response shows counts where it exceeds the model's by this many
#: of its standard deviations.
GUARD_SIGMAS = 3.0
#: The tool fit's rotor replaces the links-held fit's where its sum of squared residuals over
#: the excited joints is below this share of the links-held fit's: the data show a payload.
PAYLOAD_SHOWN = 0.25
#: ... and this share of the model's largest inertia on that joint: the default gains keep a
#: factor of 2 on the joint's inertia, so a smaller rotor cannot break their rule.
GUARD_SHARE = 0.25
#: Seconds between the early checks of the loop's response in the first period (while some
#: joint's rotor is not yet known): a second of a reference's motion determines a joint's
#: inertia to a fraction of a percent where it moves.
GUARD_EARLY = 1.0
#: The most checks of the loop's response in a run (the early ones, the first period's end,
#: and the first rise).
GUARD_CHECKS = 8


def learning_corner_floor(
    robot: Robot, trajectory: PeriodicTrajectory, K2: np.ndarray, *, samples: int = 64
) -> np.ndarray:
    """The lowest learning corner the guard sets, per joint, 1/s.

    ``K2_i / (GUARD_RANGE * max_t M_ii(q_d(t)))``: the largest ``lambda`` with which the
    learning error ``e1' + lambda e1`` stays in phase with the learned torque at every
    frequency on a joint whose true inertia is up to :data:`GUARD_RANGE` times the model's
    largest along the reference (see the module's notes on the learning guard).

    Parameters
    ----------
    robot : Robot
        The model the controller was set up with.
    trajectory : PeriodicTrajectory
    K2 : numpy.ndarray, shape (nv,)
        N m s/rad.
    samples : int
        Points per period.

    Returns
    -------
    numpy.ndarray, shape (nv,)
    """
    peak = peak_inertia(robot, trajectory, samples=samples)
    return np.asarray(K2, dtype=float) / (GUARD_RANGE * np.maximum(peak, 1e-300))


def peak_inertia(robot: Robot, trajectory: PeriodicTrajectory, *, samples: int = 64) -> np.ndarray:
    """``max_t M_ii(q_d(t))`` per joint: the largest inertia each joint moves along the
    reference, kg m^2 (kg), shape (nv,)."""
    return np.max([np.diag(M) for M in _inertias(robot, trajectory, samples)], axis=0)


def _lag_rule(
    gains: Callable[[float], tuple[np.ndarray, np.ndarray]],
    limit: float,
    Ms: list[np.ndarray],
    H: list[np.ndarray],
    dt: float,
    lag: LoopLag,
    margin: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The gains of the highest sampled-loop limit whose loop behind ``lag`` is stable at ``K2``
    and ``margin * K2`` at every sample (``Ms``, ``H``); see :func:`default_gains`."""
    holds = [zoh_step(M, h, dt) for M, h in zip(Ms, H, strict=True)]

    def worst(K1: np.ndarray, K2: np.ndarray) -> float:
        rho = 0.0
        for (M, h), hold in zip(zip(Ms, H, strict=True), holds, strict=True):
            for f in (1.0, margin):
                rho = max(rho, spectral_radius(loop_matrix(M, h, K1, f * K2, dt, lag, hold=hold)))
                if rho >= 1.0:
                    return rho
        return rho

    best, best_rho = None, np.inf
    for _ in range(LAG_STEPS):
        K1, K2 = gains(limit)
        rho = worst(K1, K2)
        if rho < 1.0:
            return K1, K2
        if rho < best_rho:
            best, best_rho = (K1, K2), rho
        limit *= 0.8
    warnings.warn(
        f"default_gains: no gains of the sampled-loop rule keep the loop behind {lag} stable "
        f"with a gain margin of {margin:g} (the least unstable has a spectral radius of "
        f"{best_rho:.4f}); the feedback may ring. Give K1 and K2, or a faster control rate.",
        RuntimeWarning,
        stacklevel=3,
    )
    return best


def _sampled_loop_cap(K2: np.ndarray, inv: list[np.ndarray], limit: float) -> np.ndarray:
    """``K2`` lowered along the fastest mode until no mode of ``M^-1 K2`` exceeds ``limit``.

    ``inv`` holds ``M^-1`` at the samples of the reference; see :func:`default_gains`.
    """
    for _ in range(200):
        k = np.sqrt(K2)
        worst, u = 0.0, None
        for Mi in inv:
            w, V = np.linalg.eigh(Mi * k[:, None] * k[None, :])
            if w[-1] > worst:
                worst, u = w[-1], V[:, -1]
        if worst <= limit * (1 + 1e-9):
            break
        share = u**2 / np.max(u**2)
        K2 = K2 * (limit / worst) ** share
    return K2


def _symmetric_stiffness(
    robot: Robot, trajectory: PeriodicTrajectory, samples: int
) -> list[np.ndarray]:
    """``sym H = (H + H^T) / 2``, ``H = d RNEA / dq``, at ``samples`` points of one period."""
    q, v, a = sample_period(trajectory, samples)
    H = [
        robot.rnea_stiffness(c, vk, ak)
        for c, vk, ak in zip(robot.configuration(q), v, a, strict=True)
    ]
    return [0.5 * (h + h.T) for h in H]


def _stiffness_rule(
    K1: np.ndarray,
    K2: np.ndarray,
    H: list[np.ndarray],
    inv: list[np.ndarray],
    limit: float,
    stiffness: float,
    top: np.ndarray,
    k1_cap: Callable[[np.ndarray], float],
) -> tuple[np.ndarray, np.ndarray]:
    """Gains raised until gravity's stiffness ``H`` leaves ``stiffness`` of ``K1 K2``.

    ``K2`` goes up in the weakest direction while the sampled-loop ``limit`` allows it
    (``K1`` following ``k1_cap``), past it ``K1``, each joint at most ``top``; see
    :func:`default_gains`.
    """
    for _ in range(50):
        lam, u = _weakest_stiffness(K1 * K2, H)
        if lam >= stiffness:
            break
        share = u**2 / np.max(u**2)
        f = min(4.0, (1.0 - lam) / (1.0 - stiffness)) ** share
        raised = K2 * f
        if max(float(w[-1]) for w in _modes(inv, raised)) <= limit * (1 + 1e-9):
            K2 = raised
            K1 = np.maximum(K1, k1_cap(K2))
            continue
        # The sampled loop allows no more K2 there: raise those joints' K1, up to ``top``.
        raised = np.minimum(K1 * f, np.maximum(K1, top))
        if np.allclose(raised, K1):
            break  # neither allows more: a faster control rate is needed
        K1 = raised
    return K1, K2


def _weakest_stiffness(K: np.ndarray, H: list[np.ndarray]) -> tuple[float, np.ndarray]:
    """The smallest eigenvalue of ``K^-1/2 (diag K + H) K^-1/2`` over the samples ``H``, and its
    unit eigenvector (see :func:`default_gains`)."""
    k = 1.0 / np.sqrt(K)
    worst, u = np.inf, None
    for h in H:
        w, V = np.linalg.eigh(np.eye(len(K)) + h * k[:, None] * k[None, :])
        if w[0] < worst:
            worst, u = float(w[0]), V[:, 0]
    return worst, u


def feedback_rate(
    robot: Robot, trajectory: PeriodicTrajectory, K2: np.ndarray, *, samples: int = 64
) -> float:
    """The slowest decay rate of the feedback ``K2 e2`` along the trajectory, 1/s.

    ``min_i K2_i / max_t M_ii(q_d(t))``: the joint whose error the feedback removes most slowly,
    where its inertia is largest. With :func:`default_gains` it is ``bandwidth`` (50 1/s) on
    every joint that the sampled-loop cap leaves alone.
    """
    Ms = _inertias(robot, trajectory, samples)
    peak = np.max([np.diag(M) for M in Ms], axis=0)
    return float(np.min(np.asarray(K2, dtype=float) / peak))


#: Each node's own weight converges at this rate under the default learning rate, 1/s: an
#: e-fold in 16 s, about 2.5 periods of the default 2 pi s reference (see
#: :func:`default_gamma`).
NODE_RATE = 1.0 / 16.0
#: ``rho`` where no nodes are known to normalize by: :data:`NODE_RATE` at 40 K-means nodes of
#: the spacing width, whose ``mean_t |S|^2`` is 1.25 on every arm checked.
DEFAULT_RATE = 2.0
#: The default learning rate keeps ``rho dt max_t |S|^2`` at most this: a quarter of the sampled
#: law's own stability edge, 2 (see :func:`default_gamma`).
STEP_SHARE = 0.5
#: Most feature values (samples x nodes) :func:`feature_energy` evaluates.
PEAK_BUDGET = 4_000_000


def feature_energy(centers: np.ndarray, sigma: float, Z: np.ndarray) -> tuple[float, float]:
    """``mean_t |S(Z_d(t))|^2`` and ``max_t |S(Z_d(t))|^2`` over the samples ``Z`` (K, 3 nv).

    The mean is the trace of ``R = mean_t S S^T``, the max bounds its spectrum. ``Z`` is evenly
    subsampled so that at most :data:`PEAK_BUDGET` activations are evaluated (at least 16
    samples).
    """
    m = len(centers)
    keep = max(16, PEAK_BUDGET // max(1, m))
    S = GaussianRBF(centers, sigma)(Z[:: max(1, -(-len(Z) // keep))])
    e = np.einsum("ij,ij->i", S, S)
    return float(e.mean()), float(e.max())


def default_rate(m: int, energy: tuple[float, float], dt: float | None = None) -> float:
    """The default ``rho = Gamma_i / K2_i`` of ``m`` nodes, 1/s (see :func:`default_gamma`).

    ``rho = NODE_RATE * m / mean_t |S|^2``, at most ``STEP_SHARE / (dt max_t |S|^2)``.

    Parameters
    ----------
    m : int
        Number of nodes.
    energy : (float, float)
        ``mean_t |S|^2`` and ``max_t |S|^2`` along the reference (:func:`feature_energy`).
    dt : float, optional
        Control period, s (the sampled law's cap).
    """
    mean, peak = energy
    rho = NODE_RATE * m / max(mean, 1e-300)
    if dt is not None:
        rho = min(rho, STEP_SHARE / (dt * max(peak, 1e-300)))
    return rho


def default_gamma(
    K2: np.ndarray,
    rate: float | None = None,
    *,
    m: int | None = None,
    energy: tuple[float, float] | None = None,
    dt: float | None = None,
) -> np.ndarray:
    """Default learning rate ``Gamma_i = rho K2_i`` (N m/rad).

    **Every joint alike.** Near convergence ``e2_i ~ (F_i - W_i^T S) / K2_i``, so
    ``W_i' = Gamma_i S e2_i`` is, over a period, the gradient flow ``W_i' = rho (b_i - R W_i)``
    with ``R = mean_t S S^T`` and ``rho = Gamma_i / K2_i`` (:mod:`rbfnn.capacity`): a ``Gamma``
    proportional to ``K2`` makes it the same on every joint, heavy or light.

    **Every node alike, whatever m.** Alone, node ``j``'s weight converges at
    ``rho R_jj``, ``R_jj = mean_t S_j^2`` (how long and how strongly the orbit lights it).
    The more nodes share the orbit, the less each is lit: with K-means nodes at their spacing
    width ``mean_t |S|^2 = trace R`` stays near 1.25 whatever ``m``, so ``R_jj`` falls as
    ``1/m`` and a constant ``rho`` learns twice as slowly with twice the nodes. The rule keeps
    the mean node rate at :data:`NODE_RATE`: ``rho = NODE_RATE * m / trace R``
    (:func:`default_rate`). On K-means nodes that is ``rho`` = 2 1/s at 40 nodes, 4 at 80 and
    12 at 240; a node set that overlaps more (a wide lattice, random nodes) has a larger
    ``trace R`` and gets a smaller ``rho``. The directions of ``R`` that the orbit excites
    less than the mean node are learned more slowly; the floor at a finite time accounts for
    them (:func:`rbfnn.capacity.capacity`).

    **The sampled law's bound.** One tick of the law moves the network's output by
    ``rho dt |S|^2`` times the error it sees (LMS), so past ``rho dt |S|^2 = 2`` it overshoots
    and grows. With ``dt``, the default ``rho`` is capped at ``STEP_SHARE / (dt max_t |S|^2)``,
    a quarter of that edge. K-means nodes at their width have ``|S|^2`` near 1.5 (the cap is
    300 1/s at 1 kHz and never binds); a wide lattice does not: the 4-joint chain's 531,441
    nodes at width 3.4 have ``|S|^2`` = 1.3e4, where ``rho = 2`` diverged in 55 ticks. That
    edge is the ideal loop's; behind delays the controller (:class:`rbfnn.controllers.RBFNN`)
    lowers the rule's rate further by :func:`learning_step`.

    A rate normalized by the fastest mode, ``lambda_max(R)``, instead of the mean one slowed
    wide, overlapping node sets a hundredfold (the 2-joint chain's 729-node lattice at width 2,
    ``lambda_max`` = 13, reached 7.8e-3 rad after 10 periods against 9.6e-4 with ``rho = 2``):
    there one common mode is fast and the rest are not. The paper's ``Gamma = 6`` with
    ``K2 = (3, 1.8)`` is ``rho`` = 2 and 3.3 at 20 nodes.

    Parameters
    ----------
    K2 : numpy.ndarray, shape (nv,)
    rate : float, optional
        ``rho``, 1/s; an explicit rate is used as given.
    m : int, optional
        Number of nodes (with ``energy``).
    energy : (float, float), optional
        ``mean_t |S|^2`` and ``max_t |S|^2`` of the nodes (:func:`feature_energy`); without
        them ``rho`` = :data:`DEFAULT_RATE`.
    dt : float, optional
        Control period, s.

    Returns
    -------
    numpy.ndarray, shape (nv,)
    """
    if rate is not None:
        rho = float(rate)
    elif m is not None and energy is not None:
        rho = default_rate(m, energy, dt)
    else:
        rho = DEFAULT_RATE
    return rho * np.asarray(K2, dtype=float)


#: The factor on the learning step at which the loop behind a lag must still be stable
#: (:func:`learning_step`), the gain margin of :func:`default_gains`.
LEARNING_MARGIN = 2.0


def learning_step(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    K1: np.ndarray,
    K2: np.ndarray,
    dt: float,
    lag: LoopLag | None,
    step: float,
    *,
    samples: int = 64,
    margin: float = LEARNING_MARGIN,
) -> float:
    """The largest learning step ``g = rho dt max_t |S|^2``, at most ``step``, that the loop
    behind ``lag`` keeps stable.

    The sampled law's bound of :func:`default_gamma` (``g`` at most :data:`STEP_SHARE`) holds
    where the controller sees its error at once. Behind a delay or a differenced velocity the
    learned torque, fed back through the arm, answers late: with ``u`` the network's output,
    ``u_{k+1} = u_k + g K2 e2_k`` closes a second loop around the feedback, and where ``g``
    is large against the feedback's own rate (a wide lattice, whose ``|S|^2`` is in the
    hundreds) a tick of delay makes it ring and grow. The 3-joint finger's 19,683-node lattice
    at ``g`` = 0.5 diverged within 5 s behind the industrial profile's tick and differenced
    velocity, and holds at ``g`` = 0.125.

    The check steps that loop, linearized at each sample of the reference
    (:func:`rbfnn.sampled_loop.loop_matrix` with ``learning=g``); while it is unstable at
    ``g`` or ``margin * g`` somewhere, ``g`` is lowered by a fifth (at most :data:`LAG_STEPS`
    times). The ideal loop (no ``lag``) keeps ``step``; so does a loop whose feedback alone is
    already unstable there, which no learning rate mends. K-means nodes, whose ``|S|^2`` is
    near 1.5, have ``g`` = 0.003 at 1 kHz and keep it on every loop checked.

    Parameters
    ----------
    robot : Robot
        The controller's model.
    trajectory : PeriodicTrajectory
    K1 : numpy.ndarray, shape (nv,)
        1/s.
    K2 : numpy.ndarray, shape (nv,)
        N m s/rad.
    dt : float
        Control period, s.
    lag : rbfnn.sampled_loop.LoopLag or None
    step : float
        The step before the check, ``rho dt max_t |S|^2``.
    samples : int
        Points per period.
    margin : float
        The factor on ``g`` at which the loop must still be stable.

    Returns
    -------
    float
    """
    if lag is None or lag.ideal or step <= 0:
        return step
    Ms = _inertias(robot, trajectory, samples)
    H = _symmetric_stiffness(robot, trajectory, samples)
    holds = [zoh_step(M, h, dt) for M, h in zip(Ms, H, strict=True)]

    def radius(g: float) -> float:
        worst = 0.0
        for M, h, hold in zip(Ms, H, holds, strict=True):
            worst = max(worst, spectral_radius(loop_matrix(M, h, K1, K2, dt, lag, hold=hold,
                                                           learning=g)))  # fmt: skip
            if worst >= 1.0:
                break
        return worst

    if radius(0.0) >= 1.0:
        return step
    g = step
    for _ in range(LAG_STEPS):
        if radius(g) < 1.0 and radius(margin * g) < 1.0:
            return g
        g *= 0.8
    return g


def default_w0(
    robot: Robot, trajectory: PeriodicTrajectory, m: int, *, factor: float = 10.0, samples: int = 64
) -> float:
    """Default switching threshold ``W0`` of the delta-modification (N m).

    ``W0 = factor * sqrt(m) * max_{i,t} |tau_i(t)|`` with ``tau`` the nominal inverse dynamics
    along the reference: ``factor`` times the norm of a weight column that reproduces the
    largest torque with every node. The modification ``-delta0 W`` biases the weights once a
    column reaches ``W0``, so ``W0`` must sit above what the task needs (the paper's 10 suits
    its 2-DOF arm, not a UR5 whose shoulder needs 60 N m); ``factor = 10`` leaves room for
    dynamics the model does not know (payload, friction).

    Parameters
    ----------
    robot : Robot
    trajectory : PeriodicTrajectory
    m : int
        Number of nodes.
    factor : float
    samples : int

    Returns
    -------
    float
    """
    scale = float(np.abs(reference_torques(robot, trajectory, samples)).max())
    return factor * np.sqrt(m) * max(scale, 1e-3)


def default_ctc_gains(dt: float, omega: float = 10.0) -> tuple[float, float]:
    """Computed-torque gains ``kp = w^2``, ``kd = 2 w`` (critically damped).

    ``w = min(omega, 0.1 / dt)`` rad/s. :class:`~rbfnn.controllers.ctc.ComputedTorque` takes
    them as ``K1 = kp / kd = w / 2`` and ``K2 = kd``.
    """
    w = min(omega, 0.1 / dt)
    return w * w, 2.0 * w


def adaptation_excitation(ctrl, trajectory: PeriodicTrajectory, *, samples: int = 64) -> np.ndarray:
    """``A = mean_t Y^T K_D^-1 Y`` (P, P): how the reference excites a Slotine-Li controller's
    parameters, with ``Y`` its regressor at the desired state over one period.

    Parameters
    ----------
    ctrl : SlotineLi
        Set up up to its gains (its ``desired_regressor`` and ``K2_`` are used).
    trajectory : PeriodicTrajectory
    samples : int
        Points per period.
    """
    q, v, a = sample_period(trajectory, samples)
    configs = ctrl.robot_.configuration(q)
    inv_k = 1.0 / np.asarray(ctrl.K2_, dtype=float)
    A = 0.0
    for qc, vk, ak in zip(configs, v, a, strict=True):
        Y = ctrl.desired_regressor(qc, vk, ak)
        A = A + Y.T @ (Y * inv_k[:, None])
    return A / len(configs)


def default_adaptation(A: np.ndarray, rate: float = 2.0) -> np.ndarray:
    """Default Slotine-Li adaptation gains ``Gamma`` (P,) from the excitation ``A``.

    Near the reference ``s ~ -K_D^-1 Y theta_err``, so the law ``theta' = -Gamma Y^T s`` moves
    the parameter error as ``theta_err' = -Gamma A theta_err`` with ``A`` from
    :func:`adaptation_excitation`. ``Gamma = (rate / lambda) D`` with ``D = diag(A)^-1`` (each
    parameter scaled by its own excitation, floored at a thousandth of the most excited one's,
    so that a barely excited parameter's gain stays bounded) and ``lambda`` the largest
    eigenvalue of ``D^1/2 A D^1/2``: the fastest parameter mode then converges at ``rate``
    (1/s), a decade and more below the feedback's default 50 1/s, as RBFNN's learning corner
    is (:func:`default_gamma`).

    Parameters
    ----------
    A : numpy.ndarray, shape (P, P)
    rate : float
        1/s.

    Returns
    -------
    numpy.ndarray, shape (P,)
    """
    d = np.diag(A).copy()
    D = 1.0 / np.maximum(d, 1e-3 * d.max())
    r = np.sqrt(D)
    lam = float(np.linalg.eigvalsh(A * r[:, None] * r[None, :])[-1])
    return (rate / lam) * D


def floor_target(trajectory: PeriodicTrajectory, *, samples: int = 1024) -> np.ndarray:
    """The tracking floor ``m="auto"`` aims for, per joint, rad (m) (see :data:`FLOOR_CAP`).

    ``min(FLOOR_FRACTION * (max q_d - min q_d) / 2, FLOOR_CAP)``: a joint that barely moves
    asks for a floor in proportion.
    """
    q, _, _ = sample_period(trajectory, samples)
    half = 0.5 * (q.max(axis=0) - q.min(axis=0))
    return np.minimum(FLOOR_FRACTION * half, FLOOR_CAP)


def auto_nodes(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    dt: float,
    Z: np.ndarray,
    K1: np.ndarray,
    K2: np.ndarray,
    gamma: np.ndarray | None = None,
    *,
    rate: float | None = None,
    sigma: float | None = None,
    seed: int = 0,
    n_init: int = 10,
    target: np.ndarray | None = None,
    friction: np.ndarray | None = None,
) -> tuple[np.ndarray, float, Capacity]:
    """The fewest K-means nodes, with their width, whose predicted floor is below the target
    (``m="auto"``, ``sigma="auto"``).

    For each ``m`` of :data:`AUTO_M` within the cost cap :data:`AUTO_BUDGET`: K-means over the
    samples ``Z``, and the capacity check (:func:`rbfnn.capacity.capacity`) at
    :data:`FLOOR_HORIZON` s of learning, with the default learning rate of each width, at the
    widths :data:`AUTO_WIDTHS` times :func:`default_sigma`. The rule's width is kept unless
    another one's floor is :data:`WIDTH_GAIN` times lower. The first ``m`` whose floor is at
    most ``target`` on every joint is taken; if none is, the one with the lowest floor relative
    to the target.

    Parameters
    ----------
    robot : Robot
        The nominal model.
    trajectory : PeriodicTrajectory
    dt : float
        Control period, s.
    Z : numpy.ndarray, shape (K, 3 nv)
        The samples of ``Z_d`` to cluster.
    K1, K2 : numpy.ndarray, shape (nv,)
    gamma : numpy.ndarray, shape (nv,), optional
        The learning rate the network will use, N m/rad; default :func:`default_gamma` (with
        ``rate``, if given).
    rate : float, optional
        ``rho`` of :func:`default_gamma`, 1/s.
    sigma : float, optional
        The width of every node set; default: chosen as above.
    seed, n_init : int
        K-means ``random_state`` and restarts.
    target : numpy.ndarray, shape (nv,), optional
        rad (m); default :func:`floor_target`.
    friction : numpy.ndarray, shape (nv,), optional
        The plant's dry friction, N m (:attr:`rbfnn.Plant.dry_friction`). The torque to learn
        then has its step ``friction * sign(q'_d)`` at each reversal of a joint, which a sum of
        Gaussians smooth in ``Z_d`` rounds off over about a node's spacing: the check counts
        it, and takes more and narrower nodes where that rounding is what sets the floor. The
        network still learns the friction from its own weights; nothing of it enters the
        torque.

    Returns
    -------
    centers : numpy.ndarray, shape (m, 3 nv)
    sigma : float
    capacity : Capacity
        The check of the chosen nodes.
    """
    target = floor_target(trajectory) if target is None else np.asarray(target, dtype=float)
    fit = fit_samples(robot, trajectory, dt)
    nv = robot.nv
    if friction is not None:
        Zf, tau = fit
        fit = (Zf, tau + np.asarray(friction, dtype=float) * np.sign(Zf[:, nv : 2 * nv]))
    ms = [m for m in AUTO_M if m <= len(Z) and (m <= DEFAULT_M or m * 3 * nv <= AUTO_BUDGET)]
    best = None
    for m in ms or [len(Z)]:  # fewer samples than DEFAULT_M: a node on each
        C = kmeans_centers(Z, m, seed=seed, n_init=n_init)
        rule = default_sigma(C) if sigma is None else sigma
        widths = [f * rule for f in AUTO_WIDTHS] if sigma is None else [sigma]
        checks = [
            (float(np.max(cap.floor / target)), width, cap)
            for width, cap in _width_checks(
                robot, trajectory, C, widths, dt, K1, K2, Z, FLOOR_HORIZON, fit, gamma, rate
            )
        ]
        score, width, cap = next((c for c in checks if c[1] == rule), checks[0])
        other = min(checks, key=lambda c: c[0])
        if other[0] * WIDTH_GAIN <= score:  # clearly better than the rule's
            score, width, cap = other
        if best is None or score < best[0]:
            best = (score, C, width, cap)
        if score <= 1.0:
            break
    return best[1], best[2], best[3]


#: The widths of the small sweep :func:`best_width` makes: these multiples of a scheme's rule
#: (:func:`rbfnn.nodes.scheme_sigma`).
WIDTH_SWEEP = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)


def best_width(
    robot: Robot,
    trajectory: PeriodicTrajectory,
    centers: np.ndarray,
    rule: float,
    dt: float,
    K1: np.ndarray,
    K2: np.ndarray,
    Z: np.ndarray,
    *,
    horizon: float = FLOOR_HORIZON,
    fit: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[tuple[float, Capacity]]:
    """The capacity check of ``centers`` at each width of :data:`WIDTH_SWEEP` times ``rule``,
    with the default learning rate of that width (:func:`default_gamma`) after ``horizon`` s,
    best first (the lowest worst-joint floor).

    Parameters
    ----------
    robot, trajectory, centers, dt, K1, K2
        As for :func:`rbfnn.capacity.capacity`.
    rule : float
        The scheme's width.
    Z : numpy.ndarray, shape (K, 3 nv)
        Samples of ``Z_d`` (for the learning rate, :func:`feature_energy`).
    horizon : float
        s.
    fit : (Z, tau), optional
        :func:`rbfnn.capacity.fit_samples`, reused.

    Returns
    -------
    list of (float, Capacity)
    """
    fit = fit_samples(robot, trajectory, dt) if fit is None else fit
    widths = [f * rule for f in WIDTH_SWEEP]
    out = _width_checks(robot, trajectory, centers, widths, dt, K1, K2, Z, horizon, fit)
    return sorted(out, key=lambda wc: float(wc[1].floor.max()))


def _width_checks(
    robot, trajectory, centers, widths, dt, K1, K2, Z, horizon, fit, gamma=None, rate=None
) -> list[tuple[float, Capacity]]:
    """The capacity check of ``centers`` at each of ``widths`` after ``horizon`` s, with
    ``gamma`` or else the default learning rate of that width (``rate``, if given)."""
    out = []
    for width in widths:
        g = gamma
        if g is None:
            energy = feature_energy(centers, width, Z)
            g = default_gamma(K2, rate, m=len(centers), energy=energy, dt=dt)
        cap = capacity(robot, trajectory, centers, width, dt, K1, K2, gamma=g,
                       horizon=horizon, fit=fit)  # fmt: skip
        out.append((width, cap))
    return out
