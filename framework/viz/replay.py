"""Replay saved results as a Meshcat animation the browser can play, pause and scrub.

The whole replay is one ``set_animation`` command: position and orientation tracks for every
arm and ghost node, and visibility tracks that make the tool trail appear behind the tip and
fade after ``trail_seconds``. The browser's "Animations" panel then plays, pauses, resets,
scrubs (the ``time`` slider) and changes the speed (``timeScale``); nothing in Python sleeps.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, RbfnnError
from ..result import Result
from ..validation import check_positive_scalar
from .scene import ROOT

if TYPE_CHECKING:
    from ..robots import Robot

__all__ = [
    "ReplayInfo",
    "build_replay",
    "as_results",
    "resolve_robot",
    "result_label",
    "select_frames",
]

#: Frames a replay holds at most by default (66 s at 30 frames per second).
MAX_FRAMES = 2000


@dataclass
class ReplayInfo:
    """What a replay shows.

    Attributes
    ----------
    t0, t1 : float
        Simulated time span shown, s.
    frames : int
        Animation frames.
    fps : float
        Frames per second of playback at ``timeScale`` 1.
    speed : float
        Simulated seconds per second of playback.
    names : list of str
        The runs, in the order they stand (left to right).
    note : str
        Why the span is not the whole run, when it is not.
    """

    t0: float
    t1: float
    frames: int
    fps: float
    speed: float
    names: list[str] = field(default_factory=list)
    note: str = ""


def as_results(results: Any) -> dict[str, Result]:
    """A ``{name: Result}`` from a Result, a mapping, or a sequence of Results.

    Raises
    ------
    rbfnn.errors.ParameterError
        Anything else, or an empty collection.
    """
    if isinstance(results, Result):
        return {_default_name(results, 0): results}
    if isinstance(results, Mapping):
        out = dict(results)
    elif isinstance(results, (list, tuple)):
        out = {}
        for i, r in enumerate(results):
            name = _default_name(r, i) if isinstance(r, Result) else str(i)
            while name in out:
                name += f"_{i}"
            out[name] = r
    else:
        raise ParameterError(
            "The 'result' parameter of the viewer must be a Result, a dict of name to Result "
            f"or a list of Results. Got {type(results).__name__} instead."
        )
    if not out:
        raise ParameterError("The viewer was given no result to show.")
    for name, r in out.items():
        if not isinstance(r, Result):
            raise ParameterError(
                f"The viewer's result {name!r} must be an rbfnn.Result. Got "
                f"{type(r).__name__} instead."
            )
        if len(r) == 0:
            raise ParameterError(f"The viewer's result {name!r} has no samples.")
    return out


def _default_name(r: Result, i: int) -> str:
    return result_label(r) or f"run{i}"


def result_label(r: Result) -> str | None:
    """What a run is called by what it holds: its ``meta["row"]`` (``rbfnn paper``'s runs), else
    the controller it was asked for (``meta["experiment"]["controller"]``, e.g. ``rbfnn-o``),
    else its controller's name (``meta["controller"]``); None when it says neither."""
    meta = r.meta or {}
    row = meta.get("row")
    if row:
        return str(row)
    exp = meta.get("experiment")
    if isinstance(exp, dict) and exp.get("controller"):
        return str(exp["controller"])
    ctrl = meta.get("controller", {})
    name = (ctrl.get("name") or ctrl.get("controller")) if isinstance(ctrl, dict) else ctrl
    return str(name) if name else None


def resolve_robot(
    robot: Any,
    results: Mapping[str, Result],
    *,
    lock_joints: Sequence[str] | None = None,
    cli: bool = False,
) -> Robot:
    """The robot to draw: given, or rebuilt from the first result's metadata.

    ``robot`` may be an :class:`rbfnn.Robot`, a registry name (``"ur5"``, ``"chain5-s3"``) or a
    URDF path. Without one, the arm is rebuilt from the run's ``meta``: by its registry name
    ``meta["robot"]`` when that names the file ``meta["urdf"]`` (or a generated chain, which
    has no file), else from the URDF ``meta["urdf"]``; either way with the joints of
    ``meta["locked"]`` held where the run held them.

    Parameters
    ----------
    robot : Robot, str, os.PathLike or None
    results : dict of str to Result
    lock_joints : sequence of str, optional
        More joints to lock at 0: with ``robot`` a name or path, or in addition to the run's own
        locks when the arm is rebuilt from the metadata (unused when ``robot`` is a Robot).
    cli : bool
        Word the messages for ``rbfnn view`` (its ``--robot`` and ``--lock`` options) rather
        than for the Python API.

    Returns
    -------
    Robot

    Raises
    ------
    rbfnn.errors.ParameterError
        The robot cannot be found, or its nq does not match the results'.
    """
    from .. import robots as robots_mod
    from ..robots import Robot

    if cli:
        how = "pass it with --robot NAME_OR_URDF (and --lock J1,J2 for the joints the run locked)"
    else:
        how = (
            "pass it as the 'robot' parameter: an rbfnn.Robot (e.g. rbfnn.robots.load(name, "
            "lock_joints=...)), a registry name or a URDF path"
        )
    first_name, first = next(iter(results.items()))
    meta = first.meta or {}
    extra = list(lock_joints or [])
    if isinstance(robot, Robot):
        rob = robot
    elif robot is not None:
        rob = robots_mod.load(robot, **({"lock_joints": extra} if extra else {}))
    else:
        rob = _robot_from_meta(first_name, meta, extra, how)
    run_locks = _meta_locks(meta)
    for name, r in results.items():
        if r.q.ndim != 2 or r.q.shape[1] != rob.nq or r.q_des.shape != r.q.shape:
            more = set(run_locks) - set(rob.locked)
            fewer = set(rob.locked) - set(run_locks) if "locked" in meta else set()
            if more:
                fix = (
                    f"add --lock {','.join(sorted(more))}"
                    if cli
                    else f"load it with lock_joints={sorted(more)}"
                )
                why = f"The run locked {sorted(more)}, which {rob.name!r} does not: {fix}."
                how = ""
            elif fewer:
                why = f"{rob.name!r} locks {sorted(fewer)}, which the run did not."
            else:
                why = "Is it the run's robot?"
            raise ParameterError(
                f"The result {name!r} has configurations of shape {r.q.shape} (desired "
                f"{r.q_des.shape}), but the robot {rob.name!r} has nq = {rob.nq}; expected "
                f"(N, {rob.nq}) for both. {why}" + (f" {how[0].upper()}{how[1:]}." if how else "")
            )
    return rob


def _meta_locks(meta: Mapping[str, Any]) -> dict[str, float]:
    """The joints a run locked and their values (rad or m), from its metadata."""
    locked = meta.get("locked")
    if locked is None:
        locked = meta.get("lock_joints")  # results whose meta has no "locked" key
    if not locked:
        return {}
    if isinstance(locked, Mapping):
        return {str(k): float(v) for k, v in locked.items()}
    return {str(k): 0.0 for k in locked}


def _robot_from_meta(result_name: str, meta: Mapping[str, Any], extra: list[str], how: str):
    """The arm a run simulated, rebuilt from its ``meta`` (see :func:`resolve_robot`)."""
    from .. import robots as robots_mod

    name, urdf = meta.get("robot"), meta.get("urdf")
    locks = _meta_locks(meta)
    for j in extra:
        locks.setdefault(j, 0.0)
    kwargs: dict[str, Any] = {"lock_joints": locks} if locks else {}
    what = f"robot {name!r}" + (f" (URDF {urdf})" if urdf else "")
    try:
        # The file the run simulated, when it is still there: a user's own paper_2dof.urdf
        # or a copy laid out like the registry's must not come back as the registry's arm.
        here = urdf is not None and Path(urdf).is_file()
        if name and _names_file(str(name), urdf, exact=here):
            return robots_mod.load(str(name), **kwargs)
        if urdf:
            if not here:
                raise ParameterError(
                    f"The result {result_name!r} was simulated on {what}, but that file no "
                    f"longer exists; {how}."
                )
            return robots_mod.load(urdf, name=str(name) if name else None, **kwargs)
    except ParameterError:
        raise
    except RbfnnError as exc:
        raise ParameterError(
            f"The result {result_name!r} was simulated on {what}, which could not be loaded "
            f"again ({exc}); {how}."
        ) from None
    raise ParameterError(
        f"The result {result_name!r} does not say where its robot's URDF is ({what}); {how}."
    )


def _names_file(name: str, urdf: str | None, exact: bool = False) -> bool:
    """Whether registry name ``name`` loads the file ``urdf`` (a chain: no file at all).

    ``exact``: ``urdf`` exists, and must be the registry's own file. Otherwise (a result moved
    to another machine or venv) the file's path inside its package is compared.
    """
    from ..robots import registry

    key = name.lower()
    if registry._CHAIN.fullmatch(key):
        return urdf is None
    if urdf is None:  # also a result whose meta has no "urdf"
        return key == "paper_2dof" or key in registry.ROBOTS
    if key == "paper_2dof":
        own, tail = registry.PAPER_URDF, registry.PAPER_URDF.name
    elif key in registry.ROBOTS:
        try:
            own = registry.ROBOTS[key].path()
        except RbfnnError:  # example-robot-data is not installed here
            own = None
        tail = registry.ROBOTS[key].file
    else:
        return False
    if exact:
        return own is not None and Path(urdf).resolve() == Path(own).resolve()
    return Path(urdf).as_posix().endswith("/" + tail)


def select_frames(
    t: np.ndarray,
    window: tuple[float, float] | None,
    fps: float,
    speed: float,
    max_frames: int,
) -> tuple[np.ndarray, float, float, str]:
    """Sample indices of the animation frames, the span they cover, and a note.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        The result's tick times, s.
    window : (t0, t1), optional
        Simulated span to show; default the whole run, or its last ``max_frames`` frames.
    fps, speed : float
        Playback frames per second and simulated seconds per playback second.
    max_frames : int

    Returns
    -------
    index : numpy.ndarray of int, shape (F,)
    t0, t1 : float
    note : str
    """
    t_first, t_last = float(t[0]), float(t[-1])
    note = ""
    if window is None:
        t0, t1 = t_first, t_last
        longest = (max_frames - 1) * speed / fps
        if t1 - t0 > longest + 1e-9:
            t0 = t1 - longest
            note = (
                f"showing the last {longest:g} s of {t_last - t_first:g} s (choose a span with "
                "window=(t0, t1) / --window T0,T1, or a faster speed)"
            )
    else:
        try:
            t0, t1 = (float(x) for x in window)
        except (TypeError, ValueError):
            raise ParameterError(
                f"The 'window' parameter of the viewer must be (t0, t1) in seconds. Got "
                f"{window!r} instead."
            ) from None
        if not (math.isfinite(t0) and math.isfinite(t1)) or t1 <= t0:
            raise ParameterError(
                f"The 'window' parameter of the viewer must have t0 < t1. Got {window!r} instead."
            )
        if t1 < t_first or t0 > t_last:
            raise ParameterError(
                f"The 'window' parameter of the viewer ({t0:g}-{t1:g} s) is outside the run "
                f"({t_first:g}-{t_last:g} s)."
            )
        t0, t1 = max(t0, t_first), min(t1, t_last)
    n = int(math.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    if n > max_frames:
        raise ParameterError(
            f"The replay of {t1 - t0:g} s at {fps:g} frames/s and speed {speed:g} needs {n} "
            f"frames, more than max_frames = {max_frames}; choose a shorter window or a "
            "higher speed."
        )
    times = t0 + np.arange(n) * speed / fps
    idx = np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)
    # The nearest sample, not the next one.
    prev = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[prev] - times) < np.abs(t[idx] - times), prev, idx)
    return idx.astype(int), t0, t1, note


def _finite(r: Result) -> Result:
    """The result with any non-finite configuration replaced by the last finite one.

    A diverged run's last samples can be huge or NaN; the viewer shows the arm where it last
    was rather than drawing nothing or breaking the camera.
    """
    if np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.q_des)):
        return r
    import copy

    out = copy.copy(r)
    for attr in ("q", "q_des"):
        Q = np.array(getattr(r, attr), dtype=float)
        ok = np.all(np.isfinite(Q), axis=1)
        if not ok.any():
            raise ParameterError("The result has no finite configuration to show.")
        last = np.maximum.accumulate(np.where(ok, np.arange(len(Q)), -1))
        first = int(np.argmax(ok))
        Q = Q[np.where(last < 0, first, last)]
        setattr(out, attr, Q)
    return out


def build_replay(
    vis,
    robot,
    results: Mapping[str, Result],
    *,
    window: tuple[float, float] | None = None,
    fps: float = 30.0,
    speed: float = 1.0,
    trail_seconds: float | None = None,
    max_frames: int = MAX_FRAMES,
    tool_frame: str | None = None,
    autoplay: bool = True,
) -> ReplayInfo:
    """Draw ``results`` on ``vis`` (a meshcat Visualizer) as one animation.

    Parameters
    ----------
    vis : meshcat.Visualizer
        On a server (:class:`~rbfnn.viz.windows.ServerWindow`) or a recorder
        (:class:`~rbfnn.viz.windows.SceneRecorder`).
    robot : rbfnn.Robot
    results : dict of str to Result
        Shown side by side, each with its arm, ghost and trail.
    window : (t0, t1), optional
        Simulated span, s. Default: the whole run, or its last ``max_frames`` frames.
    fps : float
        Animation frames per second.
    speed : float
        Simulated seconds per second of playback (2: twice real time).
    trail_seconds : float, optional
        How long (simulated s) the trail stays behind the tip. Default: the reference's period
        when the result knows it, else 5 s.
    max_frames : int
    tool_frame : str, optional
        The frame that leaves the trail (default: the one farthest down the last link).
    autoplay : bool
        Start playing when the page opens.

    Returns
    -------
    ReplayInfo
    """
    import meshcat.transformations as tf
    from meshcat.animation import Animation

    from .scene import (
        ArmGeometry,
        check_names,
        draw_floor,
        draw_surroundings,
        floor_height,
        label_object,
        label_transform,
    )

    fps = check_positive_scalar(fps, "fps", "the viewer")
    speed = check_positive_scalar(speed, "speed", "the viewer")
    if not isinstance(max_frames, int) or max_frames < 2:
        raise ParameterError(
            f"The 'max_frames' parameter of the viewer must be an integer >= 2. Got "
            f"{max_frames!r} instead."
        )
    names = check_names(list(results))
    runs = [_finite(r) for r in results.values()]
    if tool_frame is None:  # a tool path's own frame leaves the trail
        tool_frame = _path_frame(runs[0], robot)
    arm = ArmGeometry(robot, tool_frame)

    # Frames of each run (a shorter run holds its last pose to the end of the animation).
    frames = []
    note = ""
    for r in runs:
        idx, t0, t1, nt = select_frames(np.asarray(r.t), window, fps, speed, max_frames)
        frames.append((idx, t0, t1))
        note = note or nt
    n_frames = max(len(f[0]) for f in frames)
    if trail_seconds is None:
        period = runs[0].meta.get("period")
        trail_seconds = float(period) if period and math.isfinite(float(period)) else 5.0
    trail_seconds = check_positive_scalar(trail_seconds, "trail_seconds", "the viewer")
    grid = _Grid(arm, runs, [f[0] for f in frames])

    vis[ROOT].delete()
    anim = Animation(default_framerate=fps)
    for name, r, (idx, _, _), off in zip(names, runs, frames, grid.offsets, strict=True):
        arm.load(vis, name)
        vis[f"{ROOT}/{name}"].set_transform(tf.translation_matrix(off))
        if len(runs) > 1:
            vis[f"{ROOT}/{name}/label"].set_object(label_object(name, grid.label_size))
            vis[f"{ROOT}/{name}/label"].set_transform(
                label_transform(grid.label_at, grid.direction)
            )
        pad = np.concatenate([idx, np.full(n_frames - len(idx), idx[-1])])
        for ghost, Q in ((False, r.q), (True, r.q_des)):
            _add_arm_tracks(vis, anim, arm, name, ghost, Q, pad, fps)
        _add_trail(vis, anim, arm, r, name, idx, fps, speed, trail_seconds, n_frames)
        _add_tool_path(vis, arm, r, name)
        _add_near(vis, anim, robot, r, name, pad, fps)
    cfg = runs[0].meta.get("experiment", {}) or {}
    if cfg.get("surroundings"):
        from rbfnn.trajectories.surroundings import load_surroundings

        try:
            draw_surroundings(vis, load_surroundings(cfg["surroundings"]))
        except RbfnnError as exc:  # a file moved since the run: the replay goes on without it
            warnings.warn(f"The surroundings are not drawn: {exc}", stacklevel=2)
    z = floor_height(robot, cfg.get("floor", "auto"))
    if z is not None:
        from .scene import frame_camera

        lo, hi = draw_floor(vis, grid.lo, grid.hi, z)
        grid.camera = frame_camera(lo, hi, grid.direction)
    grid.camera.apply(vis)
    vis.set_animation(anim, play=bool(autoplay), repetitions=1)
    t0s = [f[1] for f in frames]
    t1s = [f[2] for f in frames]
    return ReplayInfo(
        t0=min(t0s), t1=max(t1s), frames=n_frames, fps=fps, speed=speed, names=names, note=note
    )


class _Grid:
    """Where each run's arm stands, side by side, and the camera that frames them all.

    Parameters
    ----------
    arm : ArmGeometry
    runs : list of Result
    frames : list of numpy.ndarray
        Each run's sample indices shown as frames.

    Attributes
    ----------
    offsets : list of numpy.ndarray, shape (3,)
        Each run's translation, m.
    direction : numpy.ndarray, shape (3,)
        The camera's viewing direction.
    label_size : float
        Height of a run's name label, m (labels are drawn when there are several runs).
    label_at : numpy.ndarray, shape (3,)
        Where a run's label stands, before its offset, m.
    camera : scene.Camera
        Frames every arm and label.
    """

    def __init__(self, arm, runs, frames) -> None:
        from .scene import frame_camera, grid_offsets, view_direction

        # Bounds of each run over its frames (a subsample is enough for the camera).
        boxes = []
        for r, idx in zip(runs, frames, strict=True):
            sub = idx[:: max(1, len(idx) // 60)]
            boxes.append(arm.bounds(np.vstack([r.q[sub], r.q_des[sub]])))
        lo_all = np.min([b[0] for b in boxes], axis=0)
        hi_all = np.max([b[1] for b in boxes], axis=0)
        self.direction, side = view_direction(lo_all, hi_all)
        width = max(float(np.abs(hi_all - lo_all) @ np.abs(side)), 0.1)
        self.label_size = 0.35 * width
        labelled = self.label_size if len(runs) > 1 else 0.0
        self.offsets = grid_offsets(len(runs), lo_all, hi_all, side, labelled)
        lo = np.min([b[0] + o for b, o in zip(boxes, self.offsets, strict=True)], axis=0)
        hi = np.max([b[1] + o for b, o in zip(boxes, self.offsets, strict=True)], axis=0)
        if len(runs) > 1:
            hi = hi + np.array([0, 0, 1.2 * self.label_size])
        self.label_at = 0.5 * (lo_all + hi_all)
        self.label_at[2] = hi_all[2] + 0.7 * self.label_size
        self.lo, self.hi = lo, hi
        self.camera = frame_camera(lo, hi, self.direction)


def _add_arm_tracks(vis, anim, arm, name: str, ghost: bool, Q, pad, fps: float) -> None:
    """One run's arm (or its ghost of the reference) as position and quaternion tracks.

    ``Q`` (N, nq) holds the configurations, ``pad`` the sample index of each frame.
    """
    from meshcat.animation import AnimationClip, AnimationTrack

    frame_ids = list(range(len(pad)))
    paths = arm.node_paths(name, ghost)
    pos = [[] for _ in paths]
    quat = [[] for _ in paths]
    for k in pad:
        for j, M in enumerate(arm.placements(Q[k], ghost)):
            pos[j].append(M.translation.tolist())
            quat[j].append(pin.Quaternion(M.rotation).coeffs().tolist())
    for j, (p, T0) in enumerate(zip(paths, arm.transforms(Q[pad[0]], ghost), strict=True)):
        vis[p].set_transform(T0)  # the pose (and mesh scale) before playing
        clip = AnimationClip(fps=fps)
        clip.tracks["position"] = AnimationTrack("position", "vector3", list(frame_ids), pos[j])
        clip.tracks["quaternion"] = AnimationTrack(
            "quaternion", "quaternion", list(frame_ids), quat[j]
        )
        anim.clips[_mpath(p)] = clip


def _add_near(vis, anim, robot, r: Result, name: str, pad, fps: float) -> None:
    """The check's shapes (:class:`rbfnn.trajectories.clearance.NearShapes`, with the run's
    floor, clearances and surroundings) in red at the frames where they are closer than their
    clearance, hidden at the others. Nothing where no shape ever is, or the arm's collision
    geometry cannot be built."""
    from meshcat.animation import AnimationClip, AnimationTrack

    from rbfnn.trajectories.clearance import NearShapes

    from .scene import near_object

    cfg = r.meta.get("experiment", {}) or {}
    clear = cfg.get("clearance") or (0.02, 0.005)
    cell = None
    try:
        if cfg.get("surroundings"):
            from rbfnn.trajectories.surroundings import load_surroundings

            cell = load_surroundings(cfg["surroundings"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check = NearShapes(robot, floor=cfg.get("floor", "auto"), clearance=tuple(clear),
                               surroundings=cell)  # fmt: skip
    except (RbfnnError, ValueError):
        return
    # Each frame's verdict and the shapes' placements, from the same forward kinematics.
    near, poses = [], []
    for x in np.asarray(r.q)[pad]:
        near.append(check(x))
        poses.append(check.placements())
    near = np.array(near)
    if not near.any():
        return
    geom = check.geometry
    frames = list(range(len(pad)))
    for k in np.flatnonzero(near.any(axis=0)).tolist():
        obj = near_object(geom.model.geometryObjects[k].geometry)
        if obj is None:
            continue
        path = f"/meshcat/{ROOT}/{name}/near/{k}"
        vis[path].set_object(*obj)
        clip = AnimationClip(fps=fps)
        clip.tracks["position"] = AnimationTrack(
            "position", "vector3", list(frames), [p[k].translation.tolist() for p in poses]
        )
        clip.tracks["quaternion"] = AnimationTrack(
            "quaternion", "quaternion", list(frames),
            [pin.Quaternion(p[k].rotation).coeffs().tolist() for p in poses])  # fmt: skip
        clip.tracks["visible"] = AnimationTrack("visible", "boolean", list(frames),
                                                [bool(v) for v in near[:, k]])  # fmt: skip
        anim.clips[_mpath(path)] = clip


def _mpath(path: str):
    from meshcat.path import Path as MPath

    return MPath(tuple(p for p in path.split("/") if p))


#: References whose tool motion the replay draws beside the trail: the tool paths, and the
#: waypoint cycles (tool points, or the tool's motion through joint waypoints).
TOOL_REFERENCES = ("circle", "eight", "path")


def _path_frame(r: Result, robot) -> str | None:
    """The frame of a tool-path run's reference (``meta["experiment"]``), when the arm has it."""
    config = r.meta.get("experiment") or {}
    if config.get("trajectory") not in TOOL_REFERENCES:
        return None
    from rbfnn.robots import tool_frame

    frame = config.get("frame") or tool_frame(robot)
    return frame if robot.model.existFrame(frame) else None


def _add_tool_path(vis, arm, r: Result, name: str) -> None:
    """A tool-path run's path, where the desired motion puts the tool over one period, drawn
    beside the trail (:data:`~.scene.PATH_COLOR`)."""
    from .scene import PATH_COLOR, trail_object

    config = r.meta.get("experiment") or {}
    period = r.meta.get("period")
    if config.get("trajectory") not in TOOL_REFERENCES or not period or len(r.t) < 2:
        return
    t = np.asarray(r.t)
    keep = np.flatnonzero(t >= t[-1] - float(period))
    ks = keep[np.unique(np.linspace(0, len(keep) - 1, min(len(keep), 400)).round().astype(int))]
    pts = arm.tool_path(np.asarray(r.q_des)[ks])
    vis[f"{ROOT}/{name}/tool_path"].set_object(trail_object(np.vstack([pts, pts[:1]]), PATH_COLOR))


def _add_trail(vis, anim, arm, r, name, idx, fps, speed, trail_seconds, n_frames) -> None:
    """The tool trail as short polylines, each shown from when the tip has drawn it until
    ``trail_seconds`` later (visibility tracks, so scrubbing back and forth is exact)."""
    from meshcat.animation import AnimationClip, AnimationTrack

    from .scene import trail_object

    trail_frames = max(1, int(round(trail_seconds * fps / speed)))
    per_chunk = max(1, int(round(trail_frames / 20)))
    last = len(idx) - 1
    starts = list(range(0, last, per_chunk))
    for c, f0 in enumerate(starts):
        f1 = min(f0 + per_chunk, last)
        k0, k1 = int(idx[f0]), int(idx[f1])
        ks = np.unique(np.linspace(k0, k1, min(k1 - k0 + 1, 24)).round().astype(int))
        if len(ks) < 2:
            continue
        pts = arm.tool_path(r.q[ks])
        path = f"{ROOT}/{name}/trail/{c:04d}"
        vis[path].set_object(trail_object(pts))
        vis[path].set_property("visible", False)
        keys, vals = [0], [False]
        keys.append(f1)
        vals.append(True)
        if f1 + trail_frames < n_frames:
            keys.append(f1 + trail_frames)
            vals.append(False)
        clip = AnimationClip(fps=fps)
        clip.tracks["visible"] = AnimationTrack("visible", "boolean", keys, vals)
        anim.clips[_mpath("meshcat/" + path)] = clip
