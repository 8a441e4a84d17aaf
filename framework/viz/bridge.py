"""The Meshcat server process: meshcat-python's bridge with a chosen host, port and quiet logs.

Run as ``python -m rbfnn.viz.bridge --host H --port P``; :class:`rbfnn.viz.server.MeshcatServer`
starts it. It differs from meshcat-python's ``meshcat-server`` in what matters for a shared or
remote machine:

- the HTTP server listens on the given host only (``meshcat-server`` listens on every
  interface whatever its URL says), on a fixed port, the next free one, or one the OS picks;
- the ZeroMQ command socket always stays on 127.0.0.1, so only local processes can draw;
- a browser that goes away mid-write cannot stall the command socket (meshcat-python's bridge
  raises in that case and never answers the client again);
- nothing is printed per connection (an unread pipe would otherwise fill up and block it);
- one ``rbfnn_batch`` request carries a whole live-view frame (every transform and the trail),
  so that a frame costs the simulating process one round trip instead of one per object;
- it exits when its parent closes its standard input, so no server outlives its run.

The first line written to standard output is JSON: ``{"zmq_url", "web_url", "host", "port"}``
on success, ``{"error": message}`` on failure (exit code 3).
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import socket
import sys

import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import tornado.websocket
import umsgpack
import zmq
from meshcat.servers.tree import SceneTree, find_node
from meshcat.servers.zmqserver import (
    VIEWER_HTML,
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)

from .server import DEFAULT_HOST, DEFAULT_PORT, PORT_RANGE, PORT_TRIES

__all__ = ["Bridge", "bind_http", "url_host", "main"]

#: The request that carries several scene commands at once: [BATCH, msgpack([[type, path,
#: command], ...])].
BATCH = b"rbfnn_batch"


class _QuietHandler(WebSocketHandler):
    """meshcat-python's websocket handler without its per-connection prints."""

    def open(self) -> None:
        self.bridge.websocket_pool.add(self)
        self.bridge.send_scene(self)

    def on_message(self, message) -> None:
        try:
            self.bridge.send_image(json.loads(message)["data"])
        except Exception:  # a malformed browser message must not take the server down
            pass

    def on_close(self) -> None:
        self.bridge.websocket_pool.discard(self)


def bind_http(host: str, port: int | None) -> tuple[list[socket.socket], int]:
    """Listening sockets on ``host``: ``port``, or the first free one from 7000, or any (0).

    Raises
    ------
    OSError
        The port (or every port tried) is taken, or the host is not an address of this machine.
    """
    if port is not None:
        socks = tornado.netutil.bind_sockets(port, address=host)
        return socks, socks[0].getsockname()[1]
    last: OSError | None = None
    for p in range(DEFAULT_PORT, DEFAULT_PORT + PORT_TRIES):
        try:
            return tornado.netutil.bind_sockets(p, address=host), p
        except OSError as exc:
            if exc.errno != errno.EADDRINUSE:
                raise
            last = exc
    raise OSError(
        errno.EADDRINUSE,
        f"ports {PORT_RANGE} are all in use ({last})",
    )


def url_host(host: str) -> str:
    """The host as it goes in a URL: this machine's name for a wildcard, IPv6 in brackets."""
    if host in ("", "0.0.0.0", "::"):
        return socket.gethostname()
    return f"[{host}]" if ":" in host else host


class Bridge(ZMQWebSocketBridge):
    """meshcat-python's ZMQ-to-websocket bridge, bound where it is told to be.

    Parameters
    ----------
    host : str
        Address the HTTP page and websocket listen on.
    port : int, optional
        HTTP port; None tries 7000 and the next ones, 0 lets the OS choose.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None) -> None:
        # The parent's __init__ binds the HTTP server to every interface and the ZMQ socket to
        # the web host; this one sets up the same attributes with the right bindings.
        self.host = host
        self.websocket_pool = set()
        self.app = self.make_app()
        self.ioloop = tornado.ioloop.IOLoop.current()
        self.zmq_socket, self.zmq_stream, _ = self.setup_zmq("tcp://127.0.0.1:*")
        self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
        socks, self.fileserver_port = bind_http(host, port)
        self.http = tornado.httpserver.HTTPServer(self.app)
        self.http.add_sockets(socks)
        self.web_url = f"http://{url_host(host)}:{self.fileserver_port}/static/"
        self.tree = SceneTree()

    def make_app(self) -> tornado.web.Application:
        return tornado.web.Application(
            [
                (
                    r"/static/(.*)",
                    StaticFileHandlerNoCache,
                    {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML},
                ),
                (r"/", _QuietHandler, {"bridge": self}),
            ]
        )

    def handle_zmq(self, frames) -> None:
        if frames[0] == BATCH:
            try:
                for kind, path, data in umsgpack.unpackb(frames[1]):
                    self.apply(kind.decode(), path.decode(), data)
            except Exception as exc:  # a malformed batch is refused, the server goes on
                self.zmq_socket.send(f"error: bad batch ({exc})".encode())
                return
            self.zmq_socket.send(b"ok")
            return
        super().handle_zmq(frames)

    def apply(self, cmd: str, path: str, data: bytes) -> None:
        """One scene command: update the tree a new browser receives, and forward it.

        The same bookkeeping as meshcat-python's bridge does for its single commands.
        """
        parts = [p for p in path.split("/") if p]
        if cmd == "delete":
            self.forward_to_websockets((None, None, data))
            if parts:
                parent = find_node(self.tree, parts[:-1])
                parent.pop(parts[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, parts)
        if not (cmd == "set_object" and node.object is not None and node.object == data):
            self.forward_to_websockets((None, None, data))
        if cmd == "set_transform":
            node.transform = data
        elif cmd == "set_object":
            node.object = data
            node.properties = []
        elif cmd == "set_property":
            node.properties.append(data)
        elif cmd == "set_animation":
            node.animation = data
        else:
            raise ValueError(f"unknown command {cmd!r}")

    def forward_to_websockets(self, frames) -> None:
        _, _, data = frames
        for ws in list(self.websocket_pool):
            self._write(ws, data)

    def send_scene(self, websocket) -> None:
        from meshcat.servers.tree import walk

        for node in walk(self.tree):
            for data in (node.object, *node.properties, node.transform, node.animation):
                if data is not None and not self._write(websocket, data):
                    return

    def _write(self, ws, data: bytes) -> bool:
        """Send to one browser; drop it if it has gone (the command socket must still answer)."""
        try:
            ws.write_message(data, binary=True)
            return True
        except tornado.websocket.WebSocketClosedError:
            self.websocket_pool.discard(ws)
            return False

    def exit_with_parent(self) -> None:
        """Stop the loop when standard input reaches end of file (the parent has gone)."""
        fd = sys.stdin.fileno()

        def on_input(fd_: int, events: int) -> None:
            try:
                chunk = os.read(fd_, 4096)
            except OSError:
                chunk = b""
            if not chunk:
                self.ioloop.remove_handler(fd_)
                self.ioloop.stop()

        self.ioloop.add_handler(fd, on_input, tornado.ioloop.IOLoop.READ)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the server process (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m rbfnn.viz.bridge")
    p.add_argument("--host", default=DEFAULT_HOST)
    p.add_argument("--port", type=int, default=None)
    p.add_argument("--no-parent-watch", action="store_true", help="keep serving without stdin")
    args = p.parse_args(argv)
    try:
        bridge = Bridge(args.host, args.port)
    except (OSError, zmq.ZMQError) as exc:
        msg = getattr(exc, "strerror", None) or str(exc)
        print(json.dumps({"error": f"{msg} (errno {getattr(exc, 'errno', '?')})"}), flush=True)
        return 3
    print(
        json.dumps(
            {
                "zmq_url": bridge.zmq_url,
                "web_url": bridge.web_url,
                "host": args.host,
                "port": bridge.fileserver_port,
            }
        ),
        flush=True,
    )
    if not args.no_parent_watch:
        bridge.exit_with_parent()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
