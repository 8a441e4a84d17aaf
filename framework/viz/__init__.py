"""See the arm: Meshcat live view, replay, static HTML and a one-file report.

- :func:`view` replays results in a page served by a Meshcat server on a chosen host and port
  (default ``127.0.0.1:7000`` or the next free port); the browser plays, pauses and scrubs.
- :func:`to_html` writes the same replay as one HTML file that opens from disk.
- :func:`live_view` returns a callback for :func:`rbfnn.simulate` that draws the arm, a
  translucent ghost of the desired configuration and the tool trail while it simulates, at a
  capped frame rate.
- :func:`write_report` writes one self-contained HTML file: metrics, figures, settings, replay.
- :mod:`rbfnn.commands.viewer` is what the ``--view/--host/--port/--html/--report`` options
  of the commands call.

Nothing here is imported by ``import rbfnn``, and importing :mod:`rbfnn.viz` imports neither
meshcat nor a server: they load on first use.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

# The public names and the module each loads from on first use.
_WHERE = {
    "view": "api",
    "to_html": "api",
    "live_view": "live",
    "LiveView": "live",
    "write_report": "report",
    "MeshcatServer": "server",
    "Viewer": "api",
    "ViewerWarning": "server",
    "is_loopback": "server",
}

__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module 'rbfnn.viz' has no attribute {name!r}")
    return getattr(import_module(f".{mod}", __name__), name)


def __dir__() -> list[str]:
    return sorted(__all__)
