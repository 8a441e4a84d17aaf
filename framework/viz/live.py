"""The live view: a ``simulate`` callback that draws the arm in Meshcat while it simulates.

Watching must cost the simulation little, so:

- frames are capped by the wall clock (``fps``), whatever the simulated rate; between frames a
  call only stores the tool tip for the trail (every ``trail_seconds / 400`` simulated s);
- a frame's commands are pipelined and the replies collected at the next frame; if the server
  has not answered by then the frame is skipped rather than waited for;
- the server runs in its own process.

A viewer that cannot start, a server that stops answering, or any other drawing error disables
the view with one :class:`~rbfnn.viz.server.ViewerWarning`; the simulation goes on.
"""

from __future__ import annotations

import time
import warnings
from collections import deque
from typing import Any

import numpy as np

from rbfnn.trajectories.sampling import sample_period

from ..errors import ParameterError, RbfnnError
from ..validation import check_positive_scalar
from .packages import require_viewer
from .server import DEFAULT_HOST, ViewerWarning

__all__ = ["LiveView", "live_view"]


class LiveView:
    """Draw the arm (measured), its ghost (desired) and the tool trail while simulating.

    Use it as ``simulate(..., callback=view)``; it is called as ``view(t, q, q_des)``.

    Parameters
    ----------
    robot : rbfnn.Robot
    host : str
        Where the page is served (default 127.0.0.1; see :class:`~rbfnn.viz.MeshcatServer`).
    port : int, optional
        HTTP port; None: 7000 or the next free one; 0: any.
    server : MeshcatServer, optional
        Draw on a running server instead of starting one (``host``/``port`` are then unused).
    fps : float
        Most frames per wall-clock second.
    trail_seconds : float
        Simulated seconds of trail behind the tip.
    trajectory : PeriodicTrajectory, optional
        Frames the camera on one period of the reference; without it, on the arm's workspace
        (random configurations within its limits).
    tool_frame : str, optional
        Frame that leaves the trail (default: the one farthest down the last link).
    timeout : float
        Seconds without an answer after which the server counts as gone.
    quiet : bool
        Do not print the URL.
    name : str
        The run's group in the scene.
    floor : float, "auto" or None
        The floor drawn under the arm, base frame, m (:func:`~.scene.floor_height`).
    surroundings : list of Obstacle, optional
        A cell's boxes and spheres, drawn and checked
        (:func:`rbfnn.trajectories.surroundings.load_surroundings`).

    Attributes
    ----------
    active : bool
        False once the view has failed (or never started): calls then return at once.
    url : str or None
    frames : int
        Frames drawn so far.
    skipped : int
        Frames skipped because the server had not caught up.
    """

    def __init__(
        self,
        robot,
        *,
        host: str = DEFAULT_HOST,
        port: int | None = None,
        server=None,
        fps: float = 25.0,
        trail_seconds: float = 5.0,
        trajectory=None,
        tool_frame: str | None = None,
        timeout: float = 5.0,
        quiet: bool = False,
        name: str = "live",
        floor: float | str | None = "auto",
        surroundings: Any = None,
    ) -> None:
        fps = check_positive_scalar(fps, "fps", "LiveView")
        trail_seconds = check_positive_scalar(trail_seconds, "trail_seconds", "LiveView")
        timeout = check_positive_scalar(timeout, "timeout", "LiveView")
        self.robot = robot
        self.floor = floor
        self.surroundings = list(surroundings or ())
        self.min_interval = 1.0 / fps
        self.trail_seconds = trail_seconds
        self.trail_dt = self.trail_seconds / 400.0
        self.name = name
        self.active = False
        self.url: str | None = None
        self.server = server
        self.frames = 0
        self.skipped = 0
        self._own_server = False
        self._window = None
        self._trail: deque[tuple[float, np.ndarray]] = deque()
        self._last_trail_t = -np.inf
        self._last_frame = -np.inf
        self._last_q: tuple[np.ndarray, np.ndarray] | None = None
        self._near = None
        try:
            self._start(host, port, trajectory, tool_frame, timeout, quiet)
        except ParameterError:
            self.close()
            raise
        except Exception as exc:  # the viewer is optional: never stop a run for it
            self._fail(f"could not start ({exc})")

    # ------------------------------------------------------------------ set-up
    def _start(self, host, port, trajectory, tool_frame, timeout, quiet) -> None:
        require_viewer()
        import meshcat
        from meshcat.commands import SetObject

        from rbfnn.trajectories.toolpath import ToolReference

        from .scene import (
            PATH_COLOR,
            ROOT,
            ArmGeometry,
            draw_floor,
            draw_surroundings,
            floor_height,
            frame_camera,
            node,
            trail_object,
        )
        from .server import MeshcatServer
        from .windows import ServerWindow, TransformPacker, pack

        path = trajectory if isinstance(trajectory, ToolReference) else None
        if tool_frame is None and path is not None:
            tool_frame = path.frame  # the trail is that of the frame the path moves
        self.arm = arm = ArmGeometry(self.robot, tool_frame)
        if self.server is None:
            self.server = MeshcatServer(host, port)
            self._own_server = True
        self._window = ServerWindow(self.server.zmq_url, self.server.url, timeout=timeout)
        vis = meshcat.Visualizer(window=self._window)
        vis[ROOT].delete()
        arm.load(vis, self.name)
        if path is not None:  # the tool path, beside the trail
            pts = path.path.position(np.linspace(0.0, path.period, 401))
            vis[f"{ROOT}/{self.name}/tool_path"].set_object(trail_object(pts, PATH_COLOR))
        lo, hi = arm.bounds(self._framing_configurations(trajectory))
        z = floor_height(self.robot, self.floor)
        if z is not None:
            lo, hi = draw_floor(vis, lo, hi, z)
        if self.surroundings:
            draw_surroundings(vis, self.surroundings)
        frame_camera(lo, hi).apply(vis)
        self._near = self._near_shapes(vis)
        self._window.flush()
        self._arm_packers = [TransformPacker(p) for p in arm.node_paths(self.name)]
        self._ghost_packers = [TransformPacker(p) for p in arm.node_paths(self.name, ghost=True)]
        self._trail_path = node(self.name, "trail")
        # Imported once here, not per frame.
        self._set_object = SetObject
        self._trail_object = trail_object
        self._pack = pack
        self.url = self.server.url
        self.active = True
        if not quiet:
            print(f"Live view (Meshcat): {self.url}", flush=True)

    def _near_shapes(self, vis):
        """The check's shapes in red, hidden until one comes closer than its clearance
        (:class:`rbfnn.trajectories.clearance.NearShapes`); None where the arm's collision
        geometry cannot be built."""
        from meshcat.commands import SetProperty
        from meshcat.path import Path as MPath

        from rbfnn.trajectories.clearance import NearShapes

        from .scene import ROOT, near_object
        from .windows import TransformPacker

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                check = NearShapes(self.robot, floor=self.floor, surroundings=self.surroundings)
        except (RbfnnError, ValueError):
            return None
        paths = []
        for k, obj in enumerate(check.geometry.model.geometryObjects):
            path = f"/meshcat/{ROOT}/{self.name}/near/{k}"
            shown = near_object(obj.geometry)
            if shown is not None:
                vis[path].set_object(*shown)
                vis[path].set_property("visible", False)
            paths.append(path)
        self._set_property = SetProperty
        mpaths = [MPath(tuple(x for x in p.split("/") if x)) for p in paths]
        return check, [TransformPacker(p) for p in paths], mpaths, np.zeros(len(paths), bool)

    def _framing_configurations(self, trajectory) -> np.ndarray:
        robot = self.robot
        if trajectory is not None:
            q_ang, _, _ = sample_period(trajectory, 64)
            return robot.configuration(q_ang)
        rng = np.random.default_rng(0)
        return np.array([robot.neutral()] + [robot.random_configuration(rng) for _ in range(63)])

    # ------------------------------------------------------------------ the callback
    def __call__(self, t: float, q: np.ndarray, q_des: np.ndarray) -> None:
        """Record the tool tip and, at most ``fps`` times a wall-clock second, draw a frame.

        Parameters
        ----------
        t : float
            Simulated time, s.
        q, q_des : numpy.ndarray, shape (nq,)
            Measured and desired configurations.
        """
        if not self.active:
            return
        try:
            if t < self._last_trail_t:  # a new run with the same view
                self._trail.clear()
                self._last_trail_t = -np.inf
            if t - self._last_trail_t >= self.trail_dt:
                p = self.arm.tool_position(q)
                if np.isfinite(p).all():  # a diverging run's state is drawn as far as it is finite
                    self._trail.append((t, p))
                self._last_trail_t = t
                while self._trail and self._trail[0][0] < t - self.trail_seconds:
                    self._trail.popleft()
            self._last_q = (q, q_des)
            now = time.perf_counter()
            if now - self._last_frame < self.min_interval:
                return
            self._last_frame = now
            if np.isfinite(q).all() and np.isfinite(q_des).all():
                self._draw(q, q_des)
        except Exception as exc:  # never let the viewer end a run
            self._fail(f"stopped ({exc})")

    def _draw(self, q: np.ndarray, q_des: np.ndarray) -> None:
        win = self._window
        if win.poll():  # the previous frame has not been taken yet: drop this one
            self.skipped += 1
            return
        # One request per frame: every transform and the trail.
        batch = [pk(T) for pk, T in zip(self._arm_packers, self.arm.transforms(q), strict=True)]
        ghost = self.arm.transforms(q_des, ghost=True)
        batch += [pk(T) for pk, T in zip(self._ghost_packers, ghost, strict=True)]
        if len(self._trail) >= 2:
            pts = np.array([p for _, p in self._trail])
            trail = self._set_object(self._trail_object(pts), path=self._trail_path)
            batch.append(self._pack(trail))
        if self._near is not None:
            check, packers, paths, shown = self._near
            near = check(q)
            placed = check.placements()
            for k in np.flatnonzero(near | shown):
                if near[k]:
                    batch.append(packers[k](placed[k].homogeneous))
                if near[k] != shown[k]:
                    cmd = self._set_property("visible", bool(near[k]), paths[k])
                    batch.append(self._pack(cmd))
            shown[:] = near
        win.send_batch(batch)
        self.frames += 1

    def _fail(self, what: str) -> None:
        self.active = False
        warnings.warn(
            f"The live view {what}; the simulation goes on without it.",
            ViewerWarning,
            stacklevel=3,
        )
        self._close_window()

    # ------------------------------------------------------------------ the end
    def finish(self) -> None:
        """Draw the last state received and wait for the server to take it."""
        if not self.active or self._last_q is None:
            return
        try:
            self._window.flush()
            self._draw(*self._last_q)
            self._window.flush()
        except Exception as exc:
            self._fail(f"stopped ({exc})")

    def _close_window(self) -> None:
        if self._window is not None:
            try:
                self._window.close()
            except Exception:
                pass

    def close(self) -> None:
        """Close the connection, and the server if this view started it."""
        self.active = False
        self._close_window()
        if self._own_server and self.server is not None:
            self.server.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "active" if self.active else "inactive"
        return f"LiveView({self.url!r}, {state}, frames={self.frames}, skipped={self.skipped})"


def live_view(robot, **kwargs: Any) -> LiveView:
    """A live-view callback for :func:`rbfnn.simulate` (see :class:`LiveView`).

    >>> view = rbfnn.viz.live_view(robot, trajectory=traj)            # doctest: +SKIP
    >>> res = rbfnn.simulate(robot, "rbfnn-o", traj, 60.0, callback=view)  # doctest: +SKIP
    """
    return LiveView(robot, **kwargs)
