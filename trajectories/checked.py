"""The checked default reference: a Fourier series above the arm's floor and clear of itself.

:meth:`FourierTrajectory.random <rbfnn.trajectories.FourierTrajectory.random>` is the raw
generator: for a seed it scales a random series around the best conditioned of its candidate
centres, within the joint, speed, acceleration and effort limits, and nothing else. On an arm
on a table that reference may pass through the table, or through the arm itself (UR5's seed 0
is below its base plane for most of its period).

:func:`checked_reference` keeps the generator and adds the clearance check
(:func:`~rbfnn.trajectories.clearance.check_clearance`) to its choice:

- **the centre**: the generator's candidate centres (:func:`~rbfnn.trajectories.conditioned_center`
  draws them) that, standing still, keep both clearances are kept: a centre below the floor
  cannot be fixed by a smaller excursion. For a seed, they are tried in the generator's own
  order, from the one whose path keeps the joint-space inertia best conditioned (the quantity
  that caps the default gains, :func:`rbfnn.defaults.default_gains`); the first whose finished
  reference keeps both clearances over its whole period is taken. So the centre is the best
  conditioned of those above the floor and clear of the arm, and the default gains follow
  from it as from any reference;
- **the seed**: seeds are drawn from 0 until one has such a centre, at most :data:`SEEDS` of
  them. The seed used is returned (``rbfnn run`` records it).

Where the arm has no floor and no pair to check, seed 0 with its best conditioned centre is
taken, the generator's own default. No seed passing is a :class:`~rbfnn.errors.ParameterError`
that names the closest approach of seed 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rbfnn.errors import ParameterError

from .clearance import (
    DELTA,
    FLOOR_CLEARANCE,
    SELF_CLEARANCE,
    Clearance,
    _clearances,
    _model,
    check_clearance,
    configuration_clearance,
)
from .fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD, FourierTrajectory, _center_candidates

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.robots.acm import AllowedCollisions
    from rbfnn.robots.collision import CollisionGeometry

    from .surroundings import Obstacle

__all__ = ["SEEDS", "CheckedReference", "checked_reference", "standing_clear"]

#: The most seeds :func:`checked_reference` draws before it gives up.
SEEDS = 32


@dataclass(frozen=True)
class CheckedReference:
    """A reference that passed the clearance check, and how it was found.

    Attributes
    ----------
    trajectory : FourierTrajectory
    seed : int
        The generator's seed.
    clearance : Clearance
        The check's result over its period.
    tried : int
        References checked to find it (centres of every seed tried).
    """

    trajectory: FourierTrajectory
    seed: int
    clearance: Clearance
    tried: int


def standing_clear(robot: Robot, Q: np.ndarray, **kwargs) -> np.ndarray:
    """Which of the joint coordinates ``Q`` (m, nv) keep both clearances standing still,
    with a sample's margin (:data:`~rbfnn.trajectories.clearance.DELTA`): (m,) bool.
    ``kwargs`` as :func:`~rbfnn.trajectories.clearance.configuration_clearance` takes them."""
    f, d = configuration_clearance(robot, robot.configuration(Q), **kwargs)
    return _keeps(f, d, _clearances(kwargs.get("clearance", (FLOOR_CLEARANCE, SELF_CLEARANCE)),
                                    "standing_clear"))  # fmt: skip


def _keeps(f: np.ndarray, d: np.ndarray, clearance: tuple[float, float]) -> np.ndarray:
    return (f >= clearance[0] + DELTA) & (d >= clearance[1] + DELTA)


def checked_reference(
    robot: Robot,
    *,
    period: float = DEFAULT_PERIOD,
    harmonics: int = DEFAULT_HARMONICS,
    margin: float = 0.1,
    max_amplitude: float = 1.0,
    floor: float | str | None = "auto",
    clearance: tuple[float, float] = (FLOOR_CLEARANCE, SELF_CLEARANCE),
    geometry: CollisionGeometry | None = None,
    acm: AllowedCollisions | None = None,
    surroundings: list[Obstacle] | None = None,
    seeds: int = SEEDS,
) -> CheckedReference:
    """The checked default reference of ``robot`` (module notes).

    Parameters
    ----------
    robot : Robot
    period, harmonics, margin, max_amplitude
        As :meth:`FourierTrajectory.random <rbfnn.trajectories.FourierTrajectory.random>`
        takes them.
    floor, clearance, geometry, acm, surroundings
        As :func:`~rbfnn.trajectories.clearance.check_clearance` takes them.
    seeds : int
        Seeds ``0 .. seeds - 1`` are drawn in turn.

    Returns
    -------
    CheckedReference

    Raises
    ------
    rbfnn.errors.ParameterError
        No seed of the range has a reference that keeps the clearances.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ParameterError(
            f"The 'seeds' parameter of checked_reference must be an integer >= 1. Got "
            f"{seeds!r} instead."
        )
    c_floor, c_self = _clearances(clearance, "checked_reference")
    # The geometry and the matrix are read once for every check of the search.
    geometry, acm = _model(robot, geometry, acm, c_self)
    kw = {"floor": floor, "clearance": clearance, "geometry": geometry, "acm": acm,
          "surroundings": surroundings}  # fmt: skip
    cands = _center_candidates(robot)
    f, d = configuration_clearance(robot, robot.configuration(cands), **kw)
    clear = _keeps(f, d, (c_floor, c_self))
    if not clear.any():
        k = int(np.argmax(np.minimum(f - c_floor, d - c_self)))
        raise ParameterError(
            f"{robot.name}: none of the {len(cands)} candidate centres keeps the clearances "
            f"{c_floor:g} m to the floor and {c_self:g} m between links standing still (the "
            f"best: {f[k]:.4f} m above the floor, {d[k]:.4f} m between links). Give another "
            "--floor or --clearance, --no-floor, or a reference of your own."
        )
    centers = cands[clear]
    checks: list[Clearance] = []  # every reference checked, in order

    def passes(traj: FourierTrajectory) -> bool:
        checks.append(check_clearance(robot, traj, stop=True, **kw))
        return checks[-1].ok

    for seed in range(seeds):
        traj = FourierTrajectory.random(robot, period=period, harmonics=harmonics, seed=seed,
                                        margin=margin, max_amplitude=max_amplitude,
                                        center=centers, accept=passes)  # fmt: skip
        if traj is not None:
            return CheckedReference(traj, seed, checks[-1], len(checks))
    worst = checks[0].failure() if checks else None
    raise ParameterError(
        f"{robot.name}: no reference of seeds 0 to {seeds - 1} keeps the clearances "
        f"{clearance[0]:g} m to the floor and {clearance[1]:g} m between links (seed 0's best "
        f"conditioned: {worst}). Give another --floor or --clearance, --no-floor, or a "
        "reference of your own."
    )
