"""The excitation run in closed loop on an arm, and the data it gives.

An arm whose model lacks its rotors is many times heavier than the model says, and the default
gains, which scale with the model's inertia, drive it softly: on SO-101 behind the hobby chain,
PD on the URDF alone lags its reference by up to 2 rad and leaves the joints' ranges. So the
excitation runs in two stages, as identification on hardware is done (identify, retune,
identify):

1. a probe: one period of the excitation scaled by :data:`PROBE_SCALE` about its start
   (``FourierTrajectory.scaled(s, about="start")``: it stays between the start and the full
   excitation, so within its limits), under :class:`~.excitation.ExcitationPD` with the
   default gains of the model as given; the armature is fitted on it;
2. the rest of the duration on the full excitation, from the state the probe ended in (both
   start each period at the same point, where the joints move slowest), under the default gains
   of the model with the probe's armature: each excited joint's lower bound, the estimate less
   two standard deviations and at least the prior, so that a loud estimate cannot raise the
   gains past what the truth allows (the default gains keep a gain margin of 2).

Both stages' samples are fitted together (:func:`rbfnn.identification.fit`). Each result's true
joint positions are checked to have stayed within the arm's position limits, which the
Pinocchio plant does not enforce.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from .data import DEFAULT_CUTOFF, IdentificationData, from_result
from .excitation import ExcitationPD
from .fit import fit

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import FourierTrajectory

    from ..engine import Actuation, Plant, Sensing
    from ..result import Result

__all__ = ["PROBE_SCALE", "Excitation", "run_excitation", "check_within_limits", "concatenate"]

#: The probe's excursion, as a fraction of the excitation's.
PROBE_SCALE = 0.5
#: A main run that left the arm's limits runs again at this fraction of its excursion (a
#: probe at its square), at most ``MAIN_TRIES`` runs in all.
MAIN_SHRINK, MAIN_TRIES = 0.8, 3


@dataclass
class Excitation:
    """What :func:`run_excitation` ran and recorded.

    Attributes
    ----------
    results : list of Result
        The probe's run and the main run (or the one run of a duration under two periods).
    data : IdentificationData
        Their samples, the main run's times following the probe's.
    models : list of Robot
        The model each stage's gains were set from.
    gains : list of dict
        Each stage's resolved ``K1`` and ``K2`` and the breakaway push it ended with.
    """

    results: list[Result]
    data: IdentificationData
    models: list[Robot]
    gains: list[dict[str, Any]]


def check_within_limits(robot: Robot, result: Result, what: str = "The excitation") -> None:
    """Raise unless the run's true joint positions stayed within the arm's position limits.

    Raises
    ------
    rbfnn.errors.ParameterError
        Names the joint, how far past its limit it went and when.
    """
    lo, hi = robot.angle_limits()
    x = robot.angles(result.q)
    over = np.maximum(lo[None, :] - x, x - hi[None, :])
    over = np.where(np.isfinite(over), over, -np.inf)
    if not np.any(over > 0):
        return
    k, i = np.unravel_index(int(np.argmax(over)), over.shape)
    unit = robot.units()[i][0]
    raise ParameterError(
        f"{what} left the range of joint '{robot.velocity_joint(i)}': it reached "
        f"{x[k, i]:.4g} {unit} at t = {result.t[k]:.3g} s, {over[k, i]:.3g} {unit} beyond "
        f"[{lo[i]:.4g}, {hi[i]:.4g}] (the plant has no stops; a real arm would hit them). "
        "Give a larger margin or a smaller amplitude (--margin, --amplitude)."
    )


def concatenate(parts: list[IdentificationData]) -> IdentificationData:
    """Samples of several runs as one set: their stretches kept apart, sources merged.

    Raises
    ------
    rbfnn.errors.ParameterError
        Parts filtered differently (another sample spacing or filter span).
    """
    first = parts[0]
    if any(not (np.isclose(p.dt, first.dt) and np.isclose(p.span, first.span)) for p in parts):
        raise ParameterError(
            "concatenate needs data filtered alike (one cutoff, one sample spacing). Got "
            f"spacings {[p.dt for p in parts]} s and spans {[p.span for p in parts]} s instead."
        )
    alternates = [p.alternate for p in parts]
    seg, offset = [], 0
    for p in parts:
        seg.append(p.segment - p.segment.min() + offset)
        offset = int(seg[-1].max()) + 1
    cat = {k: np.concatenate([getattr(p, k) for p in parts]) for k in ("t", "q", "v", "a", "tau")}
    return IdentificationData(
        **cat,
        segment=np.concatenate(seg),
        dt=first.dt,
        span=max(p.span for p in parts),
        noise_v=np.max([p.noise_v for p in parts], axis=0),
        noise_a=np.max([p.noise_a for p in parts], axis=0),
        source={**first.source, "fitted_s": sum(p.source.get("fitted_s", 0) for p in parts)},
        alternate=None if any(a is None for a in alternates) else concatenate(alternates),
    )


def _shift(data: IdentificationData, dt: float) -> None:
    """Move ``data``'s (and its alternate's) times ``dt`` s later, in place."""
    data.t = data.t + dt
    if data.alternate is not None:
        _shift(data.alternate, dt)


def run_excitation(
    robot: Robot,
    plant: Plant,
    trajectory: FourierTrajectory,
    duration: float,
    *,
    control_dt: float = 1e-3,
    substeps: int = 1,
    integrator: str = "rk4",
    sensing: Sensing | None = None,
    actuation: Actuation | None = None,
    cutoff: float | str = DEFAULT_CUTOFF,
    progress: bool | str = False,
) -> Excitation:
    """Run the excitation in closed loop, probe then main run (see the module's notes).

    Parameters
    ----------
    robot : Robot
        The arm as declared (URDF, and any rotor inertia declared, ``model.armature``): what
        the probe's gains are set from, and the fit's prior.
    plant : Plant
        The simulated arm (its truth); an actuation's armature is added to it as in any run.
    trajectory : FourierTrajectory
        The excitation (:func:`~.excitation.excitation_reference`).
    duration : float
        Seconds of arm time in all, s. From two periods on, the first is the probe.
    control_dt, substeps, integrator, sensing, actuation
        The loop, as :func:`rbfnn.simulate` takes them.
    cutoff : float or "auto"
        The data's filter cutoff, Hz (:func:`~.data.from_positions`); one for both stages,
        ``"auto"`` judged on the main run.
    progress : bool or str
        A progress bar per stage (a str labels it).

    Returns
    -------
    Excitation

    Raises
    ------
    rbfnn.errors.ParameterError
        A stage that diverged, or left the arm's position limits (the main run: at each of
        its ``MAIN_TRIES`` excursions).
    """
    from rbfnn.robots import with_armature

    from ..simulator import simulate

    def stage(model, reference, T, q0=None, v0=None, label=""):
        ctrl = ExcitationPD()
        shown = f"{progress} {label}".strip() if isinstance(progress, str) else progress
        res = simulate(model, ctrl, reference, T, control_dt=control_dt, substeps=substeps,
                       integrator=integrator, plant=plant, sensing=sensing, actuation=actuation,
                       q0=q0, v0=v0, on_divergence="return", progress=shown)  # fmt: skip
        if not res.ok:
            raise ParameterError(f"The excitation of {robot.name} ({label}) {res.message}")
        check_within_limits(robot, res, f"The excitation of {robot.name} ({label})")
        gains = {"K1": ctrl.K1_.tolist(), "K2": ctrl.K2_.tolist(), "push": ctrl.push_.tolist()}
        return res, gains

    period = trajectory.period
    n_ticks = int(round(duration / control_dt))
    probe_ticks = int(round(period / control_dt))
    if n_ticks < 2 * probe_ticks:  # too short to probe first: one run on the model as given
        res, gains = stage(robot, trajectory, duration, label="excitation")
        return Excitation([res], from_result(res, robot, cutoff=cutoff), [robot], [gains])
    T1 = probe_ticks * control_dt
    # The probe at PROBE_SCALE of the excursion; where the model's gains are too soft for the
    # arm's rotor to keep even that within the limits, again at MAIN_SHRINK**2 of it. One tick
    # past the period, so that the main run starts from the state at its end.
    scale = PROBE_SCALE
    for attempt in range(MAIN_TRIES):
        try:
            probe = trajectory.scaled(scale, about="start")
            r1, g1 = stage(robot, probe, T1 + control_dt, label="probe")
            break
        except ParameterError:
            if attempt == MAIN_TRIES - 1:
                raise
            scale *= MAIN_SHRINK**2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the probe's fit is only for the gains
        i1 = fit(robot, from_result(r1, robot, cutoff=cutoff), warn=False)
    prior = np.asarray(robot.model.armature, dtype=float)
    low = np.where(
        i1.excited["armature"],
        np.maximum(i1.armature - 2.0 * np.nan_to_num(i1.armature_std, nan=math.inf), prior),
        prior,
    )
    model = with_armature(robot, low - prior) if np.any(low > prior) else robot
    # The main run at full amplitude; where its tracking error carries a joint past its
    # limits (soft gains behind a slow chain), again at MAIN_SHRINK of it, a few times.
    main = trajectory
    for attempt in range(MAIN_TRIES):
        try:
            r2, g2 = stage(model, main, (n_ticks - probe_ticks) * control_dt,
                           q0=r1.q[-1], v0=r1.v[-1], label="main")  # fmt: skip
            break
        except ParameterError:
            if attempt == MAIN_TRIES - 1:
                raise
            main = main.scaled(MAIN_SHRINK, about="start")
    # One filter for both stages: the main run's (its "auto" cutoff judges the full motion).
    d2 = from_result(r2, robot, cutoff=cutoff)
    d1 = from_result(r1, robot, cutoff=d2.source["cutoff_hz"])
    _shift(d2, T1)
    data = concatenate([d1, d2])
    data.source["stages"] = [
        {"name": "probe", "duration_s": T1, "scale": scale},
        {"name": "main", "duration_s": (n_ticks - probe_ticks) * control_dt,
         "model_armature": model.model.armature.tolist(),
         "scale": MAIN_SHRINK**attempt},
    ]  # fmt: skip
    return Excitation([r1, r2], data, [robot, model], [g1, g2])
