"""The viewer options of the ``rbfnn`` commands, for the commands that run simulations.

Two calls wire ``--view``, ``--host``, ``--port``, ``--html``, ``--report`` into a command::

    from rbfnn.commands import viewer

    def register(sub):
        p = sub.add_parser("run", ...)
        ...
        viewer.add_arguments(p)                     # the options, in their own group

    def run(args):
        robot, traj = ...
        with viewer.Session(args, robot, trajectory=traj) as viz:   # starts nothing unless --view
            res = rbfnn.simulate(robot, ctrl, traj, T, callback=viz.callback)
            res.save(...)                            # save first: the viewer never loses a run
            viz.finish({"RBFNN-O": res}, metrics=..., figures=[...], settings=..., out=out_dir)

``rbfnn paper``, which runs in worker processes and has no live view, calls
``viewer.finish(args, robot, run.results, metrics=..., figures=..., settings=..., out=out)``.

Nothing here imports meshcat until an option asks for it. Every viewer problem (a server that
cannot start or stops answering, a report that cannot be written) is one
``rbfnn: warning: ...`` line on stderr; the run and its saved results are never affected.
"""

from __future__ import annotations

import argparse
import os
import warnings
from collections.abc import Iterator, Mapping
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

from ..viz.packages import require_viewer
from ..viz.server import DEFAULT_HOST, DEFAULT_PORT, ViewerWarning, tunnel_command
from .args import positive_float
from .signals import honour_ctrl_c

__all__ = [
    "add_arguments",
    "Session",
    "check_installed",
    "finish",
    "cli_warnings",
    "port_type",
    "replay_note",
    "window_type",
]


def port_type(text: str) -> int:
    """argparse type: a TCP port, 0-65535 (0: any free port)."""
    try:
        p = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port in 0-65535, got {text!r}")
    return p


def window_type(text: str) -> tuple[float, float]:
    """argparse type: ``T0,T1`` in seconds with T0 < T1."""
    try:
        t0, t1 = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0,T1 in seconds, got {text!r}") from None
    if not t0 < t1:
        raise argparse.ArgumentTypeError(f"expected T0 < T1, got {text!r}")
    return t0, t1


def add_arguments(parser: argparse.ArgumentParser, *, live: bool = True) -> None:
    """Add the viewer options to a command's parser (their own help group).

    ``--view``, ``--host HOST``, ``--port PORT``, ``--html FILE``, ``--report [FILE]``,
    ``--view-window T0,T1``, ``--view-speed S``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    live : bool
        Whether the command shows the run live (the ``--view`` help says so).
    """
    g = parser.add_argument_group(
        "viewer (Meshcat in the browser; see docs/viewer.md)",
        f"The page is served on {DEFAULT_HOST} unless --host says otherwise; from another "
        f"machine use an SSH tunnel: {tunnel_command(login='USER@HOST')}.",
    )
    what = "show the arm live while it simulates, then replay" if live else "replay"
    g.add_argument(
        "--view",
        action="store_true",
        help=f"{what} the run(s) in Meshcat, serving until Ctrl-C",
    )
    g.add_argument(
        "--host",
        default=None,
        help=f"address the viewer page listens on (default {DEFAULT_HOST}; any other host is "
        "reachable without authentication and prints a warning)",
    )
    g.add_argument(
        "--port",
        type=port_type,
        default=None,
        help=f"viewer HTTP port (default {DEFAULT_PORT} or the next free one; 0: any free port)",
    )
    g.add_argument(
        "--html", metavar="FILE", default=None, help="write the replay as a standalone HTML file"
    )
    g.add_argument(
        "--report",
        metavar="FILE",
        nargs="?",
        const="",
        default=None,
        help="write a one-file HTML report: metrics, figures, settings, replay (default "
        "FILE: report.html in the output folder)",
    )
    g.add_argument(
        "--view-window",
        metavar="T0,T1",
        type=window_type,
        default=None,
        help="simulated span to replay, s (default the whole run, at most its last 66 s)",
    )
    g.add_argument(
        "--view-speed",
        metavar="S",
        type=positive_float,
        default=1.0,
        help="replay speed, simulated seconds per second (default 1)",
    )


def check_installed(args: argparse.Namespace) -> None:
    """Before any run: a viewer option (``--view``, ``--html``, ``--report``) needs the viewer.

    Raises
    ------
    rbfnn.errors.ViewerError
        A viewer option is given and the ``viz`` extra is not installed.
    """
    asked = getattr(args, "view", False) or getattr(args, "html", None)
    if asked or getattr(args, "report", None) is not None:
        require_viewer()


def replay_note(note: str, *, window: str = "--view-window", speed: str = "--view-speed") -> str:
    """A :class:`~rbfnn.viz.replay.ReplayInfo` note worded with a command's options.

    ``"showing the last 66.6 s of 100 s (choose a span with window=(t0, t1) / --window T0,T1,
    or a faster speed)"`` names the Python parameter and ``rbfnn view``'s option; a command
    names its own.
    """
    return note.replace("window=(t0, t1) / --window", window).replace(
        "a faster speed", f"a faster {speed}"
    )


@contextmanager
def cli_warnings() -> Iterator[None]:
    """Show every viewer warning as one ``rbfnn: warning: ...`` line on stderr, while inside.

    Under :func:`rbfnn.cli.main`, whose printer already does that (once per message), that
    printer stays. The previous warning settings come back on exit.
    """
    from .messages import warning_printer

    with warnings.catch_warnings():
        if not getattr(warnings.showwarning, "rbfnn_cli", False):
            warnings.showwarning = warning_printer(debug=False)
        warnings.simplefilter("always", ViewerWarning)
        yield


class Session:
    """The viewer side of one command run, driven by the parsed options.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_arguments`' options (missing ones count as unset).
    robot : rbfnn.Robot
        The simulated arm.
    trajectory : PeriodicTrajectory, optional
        Frames the live camera on one period of the reference.
    live : bool
        Start the live view when ``--view`` is given (False: only replay at the end).
    quiet : bool
        Print nothing but warnings.

    Attributes
    ----------
    callback : LiveView or None
        Pass as ``simulate(..., callback=session.callback)``; None unless ``--view`` and the
        viewer started.
    """

    def __init__(
        self,
        args: argparse.Namespace,
        robot,
        *,
        trajectory=None,
        live: bool = True,
        quiet: bool = False,
    ) -> None:
        self.args = args
        self.robot = robot
        self.quiet = quiet
        self.view = bool(getattr(args, "view", False))
        self.host = getattr(args, "host", None) or DEFAULT_HOST
        self.port = getattr(args, "port", None)
        self.replay = {
            "window": getattr(args, "view_window", None),
            "speed": getattr(args, "view_speed", None) or 1.0,
        }
        self.live = None
        self.viewer = None
        # Before the run: a bad --html or --report path must not be found after an hour.
        # (--report alone means report.html in the --out folder, which is checked already.)
        from ..io import prepare_output_options

        prepare_output_options(args, "html", "report")
        check_installed(args)  # and a missing 'viz' extra
        # Viewer warnings as one plain line each, for as long as the session lasts.
        self._stack = ExitStack()
        self._stack.enter_context(cli_warnings())
        if self.view and live:
            from ..viz.live import LiveView
            from .args import clearance_changes

            chosen = clearance_changes(args)
            floor = chosen.get("floor", "auto")
            cell = None
            if chosen.get("surroundings"):
                from rbfnn.trajectories.surroundings import load_surroundings

                cell = load_surroundings(chosen["surroundings"])
            self.live = LiveView(robot, host=self.host, port=self.port, trajectory=trajectory,
                                 quiet=quiet, floor=floor, surroundings=cell)  # fmt: skip

    @property
    def callback(self):
        return self.live if self.live is not None and self.live.active else None

    def finish(
        self,
        results: Any,
        *,
        metrics: Mapping[str, Any] | None = None,
        figures: Any = None,
        settings: Any = None,
        out: str | os.PathLike | None = None,
        title: str | None = None,
        wait: bool = True,
    ) -> dict[str, Any]:
        """Write ``--html`` and ``--report``, and serve the replay for ``--view``.

        Parameters
        ----------
        results : Result or dict of str to Result
        metrics, figures, settings, title
            For the report (see :func:`rbfnn.viz.write_report`); figures are file paths.
        out : path, optional
            The command's output folder: where ``--report`` without a file name goes.
        wait : bool
            With ``--view``, serve until Ctrl-C before returning.

        Returns
        -------
        dict
            ``"html"``, ``"report"`` (paths written), ``"viewer"`` (:class:`rbfnn.viz.Viewer`,
            when serving without waiting) and ``"errors"`` (messages of what failed).
        """
        from ..errors import RbfnnError

        done: dict[str, Any] = {"errors": []}

        def attempt(what: str, fn):
            try:
                return fn()
            except (RbfnnError, OSError) as exc:
                msg = f"{what} failed: {exc}"
                done["errors"].append(msg)
                warnings.warn(
                    msg + " (the run's results are not affected)", ViewerWarning, stacklevel=3
                )
                return None

        from ..io import write_text
        from ..viz.api import replay_page, view
        from ..viz.replay import as_results
        from ..viz.report import write_report

        runs = attempt("the viewer", lambda: as_results(results))
        if runs is None:
            return done
        if self.live is not None:
            self.live.finish()
        html = getattr(self.args, "html", None)
        report = getattr(self.args, "report", None)
        target = None
        if report is not None:
            target = Path(report) if report else Path(out or ".") / "report.html"
        page = None  # replay_page's (page, info, recorder): --report embeds the same replay
        if html or target is not None:
            what = f"writing {html}" if html else f"writing the report {target}"
            page = attempt(what, lambda: replay_page(runs, self.robot, **self.replay))
            if page is not None and page[1].note:
                # Said when serving too (rbfnn.viz.view): a file must not hide it either.
                self._say(f"Replay: {replay_note(page[1].note)}.")
        if html and page is not None:
            p = attempt(f"writing {html}", lambda: write_text(html, page[0]))
            if p is not None:
                done["html"] = p
                self._say(f"Wrote the replay to {p}")
        if target is not None and page is not None:  # a failed replay has warned already
            p = attempt(
                f"writing the report {target}",
                lambda: write_report(
                    target,
                    runs,
                    self.robot,
                    metrics=metrics,
                    figures=figures,
                    settings=settings,
                    title=title,
                    replay=self.replay,
                    prebuilt=page,
                ),
            )
            if p is not None:
                done["report"] = p
                self._say(f"Wrote the report to {p}")
        if self.view:
            server = None
            if self.live is not None and self.live.server is not None and self.live.server.alive:
                server = self.live.server
            self.viewer = attempt(
                "the replay viewer",
                lambda: view(
                    runs,
                    self.robot,
                    host=self.host,
                    port=self.port,
                    server=server,
                    quiet=True,  # said below, in this command's own option names
                    **self.replay,
                ),
            )
            if self.viewer is not None:
                info = self.viewer.info
                self._say(
                    f"Meshcat replay of {', '.join(info.names)} ({info.t0:g}-{info.t1:g} s): "
                    f"{self.viewer.url}"
                )
                if info.note:
                    self._say(f"  ({replay_note(info.note)})")
                if wait:
                    honour_ctrl_c()
                    try:  # a Ctrl-C right after the message is the same Ctrl-C
                        self._say("Serving the replay; press Ctrl-C to stop.")
                        self.viewer.wait()
                    except KeyboardInterrupt:
                        pass
                else:
                    done["viewer"] = self.viewer
        return done

    def _say(self, text: str) -> None:
        if not self.quiet:
            print(text, flush=True)

    def close(self) -> None:
        """Stop the viewer's server and restore the warning settings."""
        if self.viewer is not None:
            self.viewer.close()
        if self.live is not None:
            self.live.close()
        self._stack.close()  # safe to call twice

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def finish(args: argparse.Namespace, robot, results: Any, **kwargs: Any) -> dict[str, Any]:
    """For a command without a live view (``rbfnn paper``): ``--html``, ``--report``, ``--view``.

    Same parameters as :meth:`Session.finish`; the session is closed on return (with
    ``wait=False`` the returned viewer's server stays up until it is closed).
    """
    session = Session(args, robot, live=False)
    try:
        out = session.finish(results, **kwargs)
    finally:
        if not kwargs.get("wait", True):
            session.viewer = None  # the caller owns the returned viewer now
        session.close()
    return out
