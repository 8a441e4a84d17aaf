"""Headless Chromium for the viewer tests, driven over the DevTools protocol on a pipe.

Chromium (Debian's ``chromium`` package) runs with ``--remote-debugging-pipe``: commands go in
on its file descriptor 3 and answers come out on 4, NUL-separated JSON, so no port is opened and
no websocket client is needed. WebGL is drawn on the CPU by SwiftShader.

When no browser is installed the tests that need one are skipped, unless the environment
variable ``RBFNN_REQUIRE_BROWSER`` is set (``scripts/test.sh`` sets it after installing
Chromium), in which case they fail.
"""

from __future__ import annotations

import base64
import io
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "Chromium",
    "find_chromium",
    "require_chromium",
    "diff_mask",
    "arm_pixels",
    "example_robot_urdf",
    "REQUIRE_ENV",
]

REQUIRE_ENV = "RBFNN_REQUIRE_BROWSER"

FLAGS = (
    "--headless",
    "--no-sandbox",  # the CI runs as root
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
    "--disable-dev-shm-usage",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",  # the network is closed: no update or sync lookups
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--disable-extensions",
    "--mute-audio",
    "--hide-scrollbars",
    "--remote-debugging-pipe",
)


def find_chromium() -> str | None:
    """Path of a Chromium binary: ``$RBFNN_CHROMIUM``, ``/usr/bin/chromium`` or one on PATH."""
    env = os.environ.get("RBFNN_CHROMIUM")
    if env:  # when set, it is the only candidate
        return env if os.access(env, os.X_OK) else None
    for name in ("chromium", "chromium-browser"):
        p = shutil.which(name)
        if p:
            return p
    return None


def require_chromium() -> str:
    """The Chromium binary, or skip the test (fail when ``RBFNN_REQUIRE_BROWSER`` is set)."""
    import pytest

    exe = find_chromium()
    if exe is None:
        msg = "headless Chromium not found (Debian package 'chromium')"
        if os.environ.get(REQUIRE_ENV):
            pytest.fail(f"{msg}, but {REQUIRE_ENV} is set")
        pytest.skip(msg)
    return exe


class CDPError(RuntimeError):
    pass


class Chromium:
    """One headless Chromium with one page.

    Parameters
    ----------
    width, height : int
        Viewport, CSS pixels (device scale factor 1).
    timeout : float
        Seconds to wait for any single protocol answer.
    """

    def __init__(self, width: int = 800, height: int = 600, timeout: float = 30.0) -> None:
        self.exe = require_chromium()
        self.width, self.height, self.timeout = width, height, timeout
        self._profile = tempfile.mkdtemp(prefix="rbfnn-chromium-")
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def _fds() -> None:  # put the pipes on the descriptors Chromium expects
            # Copy first: the pipes may already sit on 3 or 4, and dup2 onto a different
            # descriptor is what makes the copy survive exec.
            a, b = os.dup(to_child_r), os.dup(from_child_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        # Chromium's own temporary folders go inside the profile, which close() removes.
        tmp = os.path.join(self._profile, "tmp")
        os.mkdir(tmp)
        self.proc = subprocess.Popen(
            [self.exe, *FLAGS, f"--user-data-dir={self._profile}", "about:blank"],
            env=dict(os.environ, TMPDIR=tmp),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=_fds,
            close_fds=False,
            start_new_session=True,  # its own process group, so close() ends its children too
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict[str, Any]] = []
        self.console: list[str] = []
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
            "sessionId"
        ]
        self.page("Page.enable")
        self.page("Runtime.enable")
        self.page(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )

    # ------------------------------------------------------------------ protocol
    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise CDPError("Chromium did not answer in time")
            ready, _, _ = select.select([self._from_child], [], [], left)
            if ready:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise CDPError(f"Chromium exited (code {self.proc.poll()})")
                self._buf += chunk
        msg, _, self._buf = self._buf.partition(b"\0")
        return json.loads(msg)

    def call(self, method: str, session: str | None = None, **params: Any) -> dict[str, Any]:
        """Send one protocol command and wait for its answer."""
        self._next_id += 1
        mid = self._next_id
        msg: dict[str, Any] = {"id": mid, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            ans = self._read_message(deadline)
            if ans.get("id") == mid:
                if "error" in ans:
                    raise CDPError(f"{method}: {ans['error']}")
                return ans.get("result", {})
            self._event(ans)

    def _event(self, ev: dict[str, Any]) -> None:
        if ev.get("method") == "Runtime.consoleAPICalled":
            args = ev["params"].get("args", [])
            self.console.append(" ".join(str(a.get("value", a.get("description"))) for a in args))
        elif ev.get("method") == "Runtime.exceptionThrown":
            self.console.append("exception: " + json.dumps(ev["params"])[:500])
        self.events.append(ev)

    def page(self, method: str, **params: Any) -> dict[str, Any]:
        return self.call(method, self.session, **params)

    # ------------------------------------------------------------------ helpers
    def goto(self, url: str) -> None:
        """Navigate and wait for the load event."""
        self.events.clear()
        self.page("Page.navigate", url=url)
        deadline = time.monotonic() + self.timeout
        while not any(e.get("method") == "Page.loadEventFired" for e in self.events):
            self._event(self._read_message(deadline))

    def evaluate(self, expression: str, await_promise: bool = False) -> Any:
        """The value of a JavaScript expression in the page."""
        r = self.page(
            "Runtime.evaluate",
            expression=expression,
            returnByValue=True,
            awaitPromise=await_promise,
        )
        if "exceptionDetails" in r:
            raise CDPError(f"{expression!r} raised: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 20.0) -> Any:
        """Poll a JavaScript expression until it is truthy; return its value."""
        deadline = time.monotonic() + timeout
        while True:
            val = self.evaluate(expression)
            if val:
                return val
            if time.monotonic() > deadline:
                raise CDPError(
                    f"timed out waiting for {expression!r}; console: {self.console[-5:]}"
                )
            time.sleep(0.1)

    def settle(self, frames: int = 3) -> None:
        """Let the page draw a few animation frames."""
        self.evaluate(
            f"new Promise(r => {{ let n = {int(frames)}; const f = () => (--n > 0 ? "
            "requestAnimationFrame(f) : r(true)); requestAnimationFrame(f); })",
            await_promise=True,
        )

    def screenshot(self, path: str | os.PathLike | None = None) -> np.ndarray:
        """A PNG of the viewport as an RGB array, shape (height, width, 3); saved if asked."""
        from PIL import Image

        data = base64.b64decode(self.page("Page.captureScreenshot", format="png")["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def close(self) -> None:
        """Stop the browser (safe to call twice: descriptors are closed once)."""
        if getattr(self, "_closed", False):
            return
        self._closed = True
        try:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=10)
            time.sleep(0.1)  # the renderer and GPU processes go with the group
        finally:
            for fd in (self._to_child, self._from_child):
                try:
                    os.close(fd)
                except OSError:
                    pass
            shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def diff_mask(img: np.ndarray, empty: np.ndarray, threshold: int = 40) -> np.ndarray:
    """Pixels whose colour differs from the empty scene's by more than ``threshold`` (0-255)."""
    d = np.abs(img.astype(np.int16) - empty.astype(np.int16)).max(axis=2)
    return d > threshold


def example_robot_urdf(relative: str) -> Path:
    """A URDF of the installed example-robot-data wheel (``ur_description/urdf/ur5_robot.urdf``).

    Located through the wheel's file list (no machine-specific path); skips when it is absent.
    """
    import importlib.metadata as md

    import pytest

    try:
        dist = md.distribution("example-robot-data")
    except md.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for f in dist.files or ():
        if str(f).endswith(relative):
            return Path(dist.locate_file(f))
    pytest.skip(f"{relative} is not in the example-robot-data wheel")


def arm_pixels(img: np.ndarray, empty: np.ndarray, margin: float = 0.08) -> tuple[float, float]:
    """Share of the view that differs from the empty scene, and share of that inside the
    central region (the camera is framed on the arm, so that is where it stands)."""
    mask = diff_mask(img, empty)
    h, w = mask.shape
    inner = mask[int(margin * h) : int((1 - margin) * h), int(margin * w) : int((1 - margin) * w)]
    total = int(mask.sum())
    return total / mask.size, (inner.sum() / total if total else 0.0)


def load_ur5():
    """The UR5 of example-robot-data (six joints; DAE visuals, STL collision meshes)."""
    import rbfnn

    return rbfnn.Robot.from_urdf(example_robot_urdf("ur_description/urdf/ur5_robot.urdf"))


def load_panda():
    """The Panda of example-robot-data with its fingers locked (seven joints)."""
    import rbfnn

    return rbfnn.Robot.from_urdf(
        example_robot_urdf("panda_description/urdf/panda.urdf"),
        lock_joints=["panda_finger_joint1", "panda_finger_joint2"],
    )


def arm_reference(robot, amplitude: float = 0.4):
    """A sinusoid on every joint around the middle of its range (elbow bent for a UR arm)."""
    from rbfnn.trajectories import Sinusoid

    lo, hi = robot.angle_limits()
    centre = np.where(np.isfinite(lo + hi), (lo + hi) / 2, 0.0)
    if robot.nv == 6:  # a UR arm: upper arm raised, elbow and wrist bent
        centre = centre + np.array([0.0, -1.3, 1.1, -1.4, -1.57, 0.0])
    return Sinusoid(
        amplitude=np.full(robot.nv, amplitude),
        omega=1.0,
        phase=np.linspace(0, np.pi, robot.nv),
        offset=centre,
    )
