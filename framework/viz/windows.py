"""Where Meshcat commands go: a running server, or an in-memory scene for a static page.

Both classes are "windows" in meshcat-python's sense: a ``meshcat.Visualizer(window=...)`` and
Pinocchio's ``MeshcatVisualizer`` send their commands through ``window.send(command)``.

- :class:`ServerWindow` talks to a server's command socket with a DEALER socket, so a frame's
  commands are pipelined rather than each waiting for its reply (meshcat-python's own window
  sends one, waits, sends the next, and waits for ever if the server has gone). Every wait has a
  timeout, after which :class:`~rbfnn.errors.ViewerError` is raised.
- :class:`SceneRecorder` keeps the scene the way the server does (one object, its properties,
  its transform and animation per path) and writes it out as a standalone HTML page with the
  Meshcat viewer inlined, which a browser opens from disk.
"""

from __future__ import annotations

import base64
import html
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import umsgpack
import zmq

from ..errors import ViewerError
from .bridge import BATCH  # costs nothing: whoever opens a window has imported meshcat (tornado)

__all__ = ["ServerWindow", "SceneRecorder", "TransformPacker", "pack", "viewer_js"]


def _msgpack_str(text: str) -> bytes:
    raw = text.encode()
    n = len(raw)
    if n < 32:
        return bytes([0xA0 | n]) + raw
    if n < 256:
        return bytes([0xD9, n]) + raw
    return b"\xda" + n.to_bytes(2, "big") + raw


_FLOAT32 = np.dtype([("tag", "u1"), ("value", ">f4")])


class TransformPacker:
    """Packs ``set_transform`` commands for one path fast (the live view sends many).

    The bytes equal ``umsgpack.packb(SetTransform(T, path).lower(),
    force_float_precision="single")``; only the 16 floats change from frame to frame.
    """

    def __init__(self, path: str) -> None:
        self.path = path.encode()
        self._head = (
            b"\x83"
            + _msgpack_str("type")
            + _msgpack_str("set_transform")
            + _msgpack_str("path")
            + _msgpack_str(path)
            + _msgpack_str("matrix")
            + b"\xdc\x00\x10"
        )
        self._buf = np.zeros(16, dtype=_FLOAT32)
        self._buf["tag"] = 0xCA

    def __call__(self, T: np.ndarray) -> tuple[bytes, bytes, bytes]:
        """(type, path, body) for the 4x4 transform ``T``."""
        self._buf["value"] = np.asarray(T, dtype=float).T.ravel()  # column-major, as three.js
        return b"set_transform", self.path, self._head + self._buf.tobytes()


def pack(command: Any) -> tuple[bytes, bytes, bytes]:
    """(type, path, msgpack body) of a meshcat command object (anything with ``lower()``).

    Floats go as single precision: positions to 0.1 micrometre at 1 m, half the bytes.
    """
    data = command.lower()
    body = umsgpack.packb(data, force_float_precision="single")
    return data["type"].encode(), data.get("path", "").encode(), body


class ServerWindow:
    """A meshcat window on a server's ZeroMQ command socket, pipelined and with timeouts.

    Parameters
    ----------
    zmq_url : str
        The server's command socket, e.g. ``tcp://127.0.0.1:41234``.
    web_url : str
        The page, for ``Visualizer.url()``.
    timeout : float
        Seconds a reply may take before the server is declared gone.
    max_pending : int
        Replies allowed in flight before :meth:`send` waits for the oldest.
    """

    def __init__(
        self, zmq_url: str, web_url: str = "", timeout: float = 5.0, max_pending: int = 64
    ) -> None:
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.timeout = float(timeout)
        self.max_pending = int(max_pending)
        self._ctx = zmq.Context.instance()
        self._sock = self._ctx.socket(zmq.DEALER)
        self._sock.setsockopt(zmq.LINGER, 0)
        self._sock.connect(zmq_url)
        self._sent: deque[float] = deque()  # send times of the requests awaiting a reply
        self.closed = False

    # ------------------------------------------------------------------ sending
    def send(self, command: Any) -> None:
        """Send one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        self.send_frames(*pack(command))

    def send_frames(self, kind: bytes, path: bytes, body: bytes) -> None:
        """Send one already packed command."""
        self._send([b"", kind, path, body])

    def send_batch(self, commands: list[tuple[bytes, bytes, bytes]]) -> None:
        """Send several packed commands ``(type, path, body)`` as one request.

        Only an :mod:`rbfnn.viz.bridge` server understands it (meshcat-server does not).
        """
        self._send([b"", BATCH, umsgpack.packb([list(c) for c in commands])])

    def _send(self, frames: list[bytes]) -> None:
        if self.closed:
            raise ViewerError("The Meshcat viewer connection is closed.")
        while len(self._sent) >= self.max_pending:
            self._receive_one(block=True)
        try:
            self._sock.send_multipart(frames, flags=zmq.NOBLOCK)
        except zmq.ZMQError as exc:
            raise ViewerError(f"The Meshcat server cannot be reached: {exc}") from None
        self._sent.append(time.monotonic())

    # ------------------------------------------------------------------ replies
    @property
    def pending(self) -> int:
        """Commands sent whose reply has not arrived yet."""
        return len(self._sent)

    def oldest_pending_age(self) -> float:
        """Seconds since the oldest unanswered command was sent (0 if none)."""
        return time.monotonic() - self._sent[0] if self._sent else 0.0

    def poll(self) -> int:
        """Collect the replies that have arrived, without waiting; the number still pending.

        Raises
        ------
        rbfnn.errors.ViewerError
            The oldest command has waited longer than the timeout.
        """
        while self._sent and self._sock.poll(0) and self._receive_one(block=False):
            pass
        if self._sent and self.oldest_pending_age() > self.timeout:
            raise ViewerError(
                f"The Meshcat server has not answered for {self.timeout:g} s; it has stopped "
                "or is overloaded."
            )
        return len(self._sent)

    def flush(self) -> None:
        """Wait for every reply (each within the timeout)."""
        while self._sent:
            self._receive_one(block=True)

    def _receive_one(self, block: bool) -> bool:
        if block:
            left = self.timeout - self.oldest_pending_age()
            if left <= 0 or not self._sock.poll(int(left * 1000) + 1):
                raise ViewerError(
                    f"The Meshcat server did not answer within {self.timeout:g} s; it has "
                    "stopped or is overloaded."
                )
        try:
            frames = self._sock.recv_multipart(flags=zmq.NOBLOCK)
        except zmq.Again:
            return False
        self._sent.popleft()
        reply = frames[-1]
        if reply.startswith(b"error"):
            raise ViewerError(f"The Meshcat server refused a command: {reply.decode()!r}")
        return True

    def request(self, what: bytes) -> bytes:
        """A plain request (``b"url"``, ``b"get_scene"``) and its answer."""
        self.flush()
        self._sock.send_multipart([b"", what])
        self._sent.append(time.monotonic())
        left = self.timeout
        if not self._sock.poll(int(left * 1000) + 1):
            raise ViewerError(f"The Meshcat server did not answer {what!r} in {left:g} s.")
        self._sent.popleft()
        return self._sock.recv_multipart()[-1]

    def close(self) -> None:
        """Drop the connection (pending replies are abandoned)."""
        if not self.closed:
            self.closed = True
            self._sock.close(linger=0)

    def __repr__(self) -> str:
        return f"ServerWindow({self.zmq_url!r}, pending={self.pending})"


class _Node(dict):
    __slots__ = ("object", "properties", "transform")

    def __init__(self) -> None:
        super().__init__()
        self.object: bytes | None = None
        self.properties: dict[str, bytes] = {}
        self.transform: bytes | None = None

    def child(self, path: list[str]) -> _Node:
        node = self
        for name in path:
            node = node.setdefault(name, _Node())
        return node

    def walk(self):
        yield self
        for child in self.values():
            yield from child.walk()


class SceneRecorder:
    """A meshcat window that records the scene instead of sending it anywhere.

    It keeps what a server would replay to a new browser: per path the last object, the last
    value of each property and the last transform; and the last animation. :meth:`html` turns
    that into a standalone page.
    """

    web_url = ""

    def __init__(self) -> None:
        self.root = _Node()
        self.animation: bytes | None = None

    def send(self, command: Any) -> None:
        self.send_frames(*pack(command))

    def send_batch(self, commands: list[tuple[bytes, bytes, bytes]]) -> None:
        for c in commands:
            self.send_frames(*c)

    def send_frames(self, kind: bytes, path: bytes, body: bytes) -> None:
        parts = [p for p in path.decode().split("/") if p]
        cmd = kind.decode()
        if cmd == "set_object":
            node = self.root.child(parts)
            node.object, node.properties = body, {}
        elif cmd == "set_transform":
            self.root.child(parts).transform = body
        elif cmd == "set_property":
            prop = umsgpack.unpackb(body)["property"]
            self.root.child(parts).properties[prop] = body
        elif cmd == "set_animation":
            self.animation = body
        elif cmd == "delete":
            if not parts:
                self.root = _Node()
            else:
                parent = self.root.child(parts[:-1])
                parent.pop(parts[-1], None)
        else:
            raise ViewerError(f"The scene recorder cannot store a {cmd!r} command.")

    def flush(self) -> None:
        pass

    def poll(self) -> int:
        return 0

    def close(self) -> None:
        pass

    def commands(self) -> list[bytes]:
        """The scene as packed commands, in an order a fresh viewer can apply.

        Objects, properties and transforms path by path, then the animation last, once every
        path it moves exists.
        """
        out: list[bytes] = []
        for node in self.root.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties.values())
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def html(self, title: str = "rbfnn replay", caption: str = "") -> str:
        """A standalone page: the Meshcat viewer and this scene, no server needed.

        Parameters
        ----------
        title : str
            The page title.
        caption : str
            A line of text over the scene (HTML-escaped).
        """
        blobs = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in self.commands())
        cap = f'<div id="rbfnn-caption">{html.escape(caption)}</div>' if caption else ""
        return _PAGE.format(title=html.escape(title), js=viewer_js(), commands=blobs, caption=cap)


def viewer_js() -> str:
    """meshcat-python's bundled viewer (three.js and the Meshcat client), as text."""
    import meshcat

    p = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        return p.read_text(encoding="utf-8").replace("</script", "<\\/script")
    except OSError as exc:
        raise ViewerError(f"{p}: cannot read the Meshcat viewer script ({exc}).") from None


# The commands run synchronously in order; window.rbfnnReady tells a test (or a script) that the
# scene is fully built.
_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #rbfnn-caption {{ position: absolute; left: 8px; bottom: 6px; font: 13px sans-serif;
    color: #fff; text-shadow: 0 0 3px #000; pointer-events: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{caption}
<script>{js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var s = atob(commands[i]);
    var b = new Uint8Array(s.length);
    for (var j = 0; j < s.length; j++) b[j] = s.charCodeAt(j);
    viewer.handle_command_bytearray(b);
  }}
  window.rbfnnReady = true;
}})();
</script>
</body>
</html>
"""
