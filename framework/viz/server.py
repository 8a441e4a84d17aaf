"""Start and stop a Meshcat server process on a chosen host and port.

The server is :mod:`rbfnn.viz.bridge` in a child process, so that serving the page and the
browser's websocket never competes with the simulation for the interpreter lock. It binds to
127.0.0.1 unless another host is asked for explicitly; any host that is not loopback gets a
warning, because Meshcat has no authentication: whoever reaches the port sees the scene. The safe
way to watch from another machine is an SSH tunnel to the loopback port::

    ssh -L 7000:127.0.0.1:7000 user@workstation    # then open http://127.0.0.1:7000/static/
"""

from __future__ import annotations

import ipaddress
import json
import os
import select
import socket
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
from typing import IO

from ..errors import ParameterError, ViewerError

__all__ = [
    "MeshcatServer",
    "ViewerWarning",
    "is_loopback",
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "PORT_TRIES",
    "PORT_RANGE",
    "tunnel_command",
    "tunnel_hint",
]

# The constants both ends share live here, not in :mod:`rbfnn.viz.bridge`: this module imports
# only the standard library, so the bridge, the windows and the CLI can all import it.
DEFAULT_HOST = "127.0.0.1"
#: The fixed port tried first; the next free ones follow (see :mod:`rbfnn.viz.bridge`).
DEFAULT_PORT = 7000
#: Ports tried from DEFAULT_PORT on, when none is given.
PORT_TRIES = 100
#: Ports tried when none is given, as text for messages: "7000-7099".
PORT_RANGE = f"{DEFAULT_PORT}-{DEFAULT_PORT + PORT_TRIES - 1}"


class ViewerWarning(UserWarning):
    """The viewer is exposed, degraded or gone; the simulation goes on regardless."""


def is_loopback(host: str) -> bool:
    """Whether ``host`` only reaches this machine (127.0.0.0/8, ::1, or a name resolving there).

    ``0.0.0.0`` and ``::`` (every interface) are not loopback, nor is a name that does not
    resolve.
    """
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except (socket.gaierror, UnicodeError):
        return False
    addrs = {info[4][0] for info in infos}
    return bool(addrs) and all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addrs)


def tunnel_command(port: int = DEFAULT_PORT, login: str = "USER@THIS_MACHINE") -> str:
    """The SSH command that forwards ``port`` to a viewer on this machine's loopback host."""
    return f"ssh -L {port}:{DEFAULT_HOST}:{port} {login}"


def tunnel_hint(port: int) -> str:
    """The SSH tunnel command that reaches a loopback viewer on ``port`` from another machine."""
    return f"{tunnel_command(port)}, then open http://{DEFAULT_HOST}:{port}/static/"


def _check_port(port: object) -> int | None:
    if port is None:
        return None
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ParameterError(
            f"The 'port' parameter of the viewer must be an integer in 0-65535 (0: any free "
            f"port) or None ({DEFAULT_PORT} or the next free one). Got {port!r} instead."
        )
    return port


def _check_host(host: object) -> str:
    if not isinstance(host, str) or not host.strip() or any(c.isspace() for c in host):
        raise ParameterError(
            f"The 'host' parameter of the viewer must be a host name or address such as "
            f"'127.0.0.1'. Got {host!r} instead."
        )
    return host.strip()


def _stop(proc: subprocess.Popen, log: IO[bytes]) -> None:
    """Terminate the server process (also run at interpreter exit)."""
    if proc.poll() is None:
        try:
            if proc.stdin:
                proc.stdin.close()  # the server exits on end of input
            proc.wait(timeout=2)
        except (OSError, subprocess.TimeoutExpired):
            proc.kill()
            proc.wait()
    for fh in (proc.stdout, log):
        try:
            fh.close()
        except (OSError, AttributeError):
            pass


class MeshcatServer:
    """A running Meshcat server process.

    Parameters
    ----------
    host : str
        Where the HTTP page listens. Default 127.0.0.1. Any other non-loopback address (e.g.
        ``0.0.0.0``) exposes the scene to the network without authentication and warns.
    port : int, optional
        HTTP port. None: 7000, or the next free port up to 7099. 0: any free port.
    timeout : float
        Seconds to wait for the server to come up.

    Attributes
    ----------
    url : str
        The page, with its trailing ``/static/``.
    zmq_url : str
        The local command socket, e.g. ``tcp://127.0.0.1:41234``.
    host : str
    port : int

    Raises
    ------
    rbfnn.errors.ParameterError
        A host or port of the wrong form.
    rbfnn.errors.ViewerError
        The server could not start: port taken, an address not on this machine, a missing
        dependency.
    """

    def __init__(
        self, host: str = DEFAULT_HOST, port: int | None = None, *, timeout: float = 30.0
    ) -> None:
        host = _check_host(host)
        port = _check_port(port)
        self.loopback = is_loopback(host)
        if not self.loopback:
            warnings.warn(
                f"The Meshcat viewer will listen on {host}, which other machines can reach. "
                "Meshcat has no authentication: anyone who can open the port sees the scene. "
                "The safe way to watch from another machine is an SSH tunnel to the default "
                f"loopback host: {tunnel_hint(port or DEFAULT_PORT)}",
                ViewerWarning,
                stacklevel=2,
            )
        cmd = [sys.executable, "-m", "rbfnn.viz.bridge", "--host", host]
        if port is not None:
            cmd += ["--port", str(port)]
        self._log = tempfile.TemporaryFile()
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        try:
            self.proc = subprocess.Popen(
                cmd,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._log,
                env=env,
                start_new_session=True,  # a Ctrl-C in a terminal reaches the parent only
            )
        except OSError as exc:
            self._log.close()
            raise ViewerError(f"The Meshcat viewer could not start: {exc}") from None
        self._finalizer = weakref.finalize(self, _stop, self.proc, self._log)
        info = self._handshake(timeout)
        if "error" in info:
            self.close()
            where = f"{host}:{port}" if port is not None else f"{host} (ports {PORT_RANGE})"
            raise ViewerError(
                f"The Meshcat viewer could not listen on {where}: {info['error']}. Expected a "
                "free port and an address of this machine (--port, --host)."
            )
        self.zmq_url: str = info["zmq_url"]
        self.url: str = info["web_url"]
        self.host: str = host
        self.port: int = int(info["port"])

    def _handshake(self, timeout: float) -> dict:
        out = self.proc.stdout
        deadline = time.monotonic() + timeout
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            ready = select.select([out], [], [], max(0.0, left))[0] if left > 0 else []
            if not ready:
                self.close()
                raise ViewerError(f"The Meshcat viewer did not start within {timeout:g} s.")
            chunk = os.read(out.fileno(), 4096)
            if not chunk:
                code = self.proc.wait()
                tail = self.log_tail()
                self.close()
                raise ViewerError(
                    f"The Meshcat viewer process exited at start-up (code {code}): {tail}"
                )
            line += chunk
        try:
            return json.loads(line.decode("utf-8", "replace").splitlines()[0])
        except (ValueError, IndexError):
            self.close()
            raise ViewerError(f"The Meshcat viewer printed {line[:200]!r} at start-up.") from None

    def log_tail(self, n: int = 400) -> str:
        """The end of the server's standard error, for messages."""
        try:
            self._log.seek(0)
            text = self._log.read().decode("utf-8", "replace").strip()
        except (OSError, ValueError):
            return ""
        return text[-n:].replace("\n", " | ") if text else "(no output)"

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def wait(self) -> None:
        """Block until the server process ends (or Ctrl-C, which is passed on)."""
        self.proc.wait()

    def close(self) -> None:
        """Stop the server process. Safe to call twice."""
        self._finalizer()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.alive else "stopped"
        return f"MeshcatServer({getattr(self, 'url', '?')!r}, {state})"
