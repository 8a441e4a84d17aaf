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
  them. The seed used is returned (``rbfnn run`` records it);
- **the meshes**: the search is made on the polytopes alone (``meshes="never"`` of
  :func:`~rbfnn.trajectories.clearance.check_clearance`, for the standing centres and every
  check). Where it finds nothing, it is made again with near pairs on the URDF's meshes
  (``"always"``): a wrist whose polytopes overlap where its meshes keep millimetres apart
  (TIAGo's, PR2's) has a default too, and an arm whose polytopes keep clear keeps the
  reference the polytopes give.

Where the arm has no floor and no pair to check, seed 0 with its best conditioned centre is
taken, the generator's own default. No seed passing is a :class:`~rbfnn.errors.ParameterError`
that names the closest approach of seed 0.

**Kept on disk.** A search checks up to hundreds of references (TIAGo's arm: 98, 2.5 minutes,
its wrist's force sensor keeps 5 to 6 mm from the link before it on every reference), and its
result depends only on what it is given. The found reference, its seed and its check are kept
as JSON beside the collision geometry (:func:`~rbfnn.robots.collision_cache.cache_dir`),
keyed by a hash of the URDF's text, its locked joints, every inertia, armature and limit of
the model, the allowed-collision matrix, the floor, the clearances, the surroundings and the
generator's arguments, and written atomically; a file that cannot be read is searched again.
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
#: Bumped when the search, or what its cache file holds, changes.
CACHE_FORMAT = 2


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
    cache: bool = True,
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
    cache : bool
        Read the result from the disk cache where these inputs were searched before, and keep
        it there (module notes). False: search, and keep nothing.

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
    args = (robot, period, harmonics, margin, max_amplitude, seeds, kw, (c_floor, c_self))
    if not cache:
        return _tiers(*args)
    path = _cache_path(robot, acm, surroundings, (period, harmonics, margin, max_amplitude,
                                                  floor, (c_floor, c_self), seeds))  # fmt: skip
    found = _load(path)
    if found is None:
        found = _tiers(*args)
        _save(path, found)
    return found


def _tiers(*args) -> CheckedReference:
    """The search on the polytopes, and where it finds nothing, on the meshes (module notes)."""
    try:
        return _search(*args, meshes="never")
    except ParameterError:
        return _search(*args, meshes="always")


def _search(robot, period, harmonics, margin, max_amplitude, seeds, kw, clear_pair, meshes):
    """The search of the module's notes (no cache), with the checks' ``meshes``."""
    c_floor, c_self = clear_pair
    clearance = kw["clearance"]
    cands = _center_candidates(robot)
    f, d = configuration_clearance(robot, robot.configuration(cands), meshes=meshes, **kw)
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
        checks.append(check_clearance(robot, traj, stop=True, meshes=meshes, **kw))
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


def _cache_path(robot: Robot, acm, surroundings, settings: tuple):
    """Where the search of these inputs is kept (module notes)."""
    import hashlib

    from rbfnn.robots.collision import DIRECTIONS
    from rbfnn.robots.collision_cache import cache_dir

    model = robot.model
    h = hashlib.sha256()
    h.update(f"{CACHE_FORMAT}|{DIRECTIONS}|{settings!r}|{robot.locked!r}|{robot.no_floor!r}"
             .encode())  # fmt: skip
    h.update(np.asarray(model.gravity.linear, dtype=float).tobytes())
    h.update((robot.xml or robot.name).encode())
    for i in range(1, model.njoints):
        h.update(np.asarray(model.inertias[i].toDynamicParameters(), dtype=float).tobytes())
    for arr in (model.armature, model.lowerPositionLimit, model.upperPositionLimit,
                model.velocityLimit, model.effortLimit, model.rotorInertia):  # fmt: skip
        h.update(np.asarray(arr, dtype=float).tobytes())
    h.update(repr(sorted(acm.reasons.items())).encode())
    h.update(repr([ob.to_dict() for ob in surroundings or ()]).encode())
    return cache_dir() / "reference" / f"{h.hexdigest()[:32]}.json"


def _save(path, found: CheckedReference) -> None:
    from rbfnn.io import write_json

    tr = found.trajectory
    doc = {"format": CACHE_FORMAT, "seed": found.seed, "tried": found.tried,
           "offset": tr.offset.tolist(), "sin": tr.sin_coeffs.tolist(),
           "cos": tr.cos_coeffs.tolist(), "period": tr.period,
           "clearance": found.clearance.to_dict()}  # fmt: skip
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_json(path, doc)
    except OSError:
        pass  # a read-only cache only costs the time


def _load(path) -> CheckedReference | None:
    import json
    import math

    try:
        doc = json.loads(path.read_text())
        if doc.get("format") != CACHE_FORMAT:
            return None
        traj = FourierTrajectory(doc["offset"], doc["sin"], doc["cos"], doc["period"])
        c = dict(doc["clearance"])
        c.pop("ok", None)
        if c["self_distance"] is None:  # no pair checked (JSON has no inf)
            c["self_distance"] = math.inf
        c["self_pair"] = tuple(c["self_pair"])
        c["surroundings_pair"] = tuple(c["surroundings_pair"])
        c["clearance"] = tuple(c["clearance"])
        return CheckedReference(traj, int(doc["seed"]), Clearance(**c), int(doc["tried"]))
    except (OSError, ValueError, KeyError, TypeError):
        return None
