"""``rbfnn view``: replay saved results in Meshcat, or write them as HTML."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run", "run_labels", "result_files"]


def register(sub: argparse._SubParsersAction) -> None:
    from ..viz.server import DEFAULT_HOST, DEFAULT_PORT, tunnel_command
    from .args import name_list, positive_float
    from .viewer import port_type, window_type

    p = sub.add_parser(
        "view",
        help="replay saved results in the browser (Meshcat), or write them as HTML",
        description="Replay one or more saved results (.npz from Result.save, rbfnn run or "
        "rbfnn paper's runs/) as a Meshcat animation: the arm, a translucent ghost of the "
        "desired configuration and the tool trail, side by side when several are given. "
        "The browser plays, pauses and scrubs it (Controls > Animations). Without --html or "
        f"--report the page is served until Ctrl-C, on {DEFAULT_HOST} by default; from another "
        f"machine use an SSH tunnel ({tunnel_command(login='USER@HOST')}) rather than --host.",
    )
    p.add_argument(
        "results",
        nargs="+",
        metavar="RESULT",
        help="saved results: .npz files, a run folder (rbfnn run --out: its result.npz) or a "
        "folder of runs (rbfnn paper --out: its runs/*.npz)",
    )
    p.add_argument(
        "--robot",
        metavar="NAME_OR_URDF",
        default=None,
        help="the arm (default: the one named in the result)",
    )
    p.add_argument(
        "--lock",
        metavar="JOINTS",
        type=name_list,
        default=None,
        help="comma-separated joints to lock at 0, in addition to those the run locked (or, "
        "with --robot, to the arm's own)",
    )
    p.add_argument(
        "--host",
        default=DEFAULT_HOST,
        help=f"address the page listens on (default {DEFAULT_HOST}; any other host is reachable "
        "without authentication and prints a warning)",
    )
    p.add_argument(
        "--port",
        type=port_type,
        default=None,
        help=f"HTTP port (default {DEFAULT_PORT} or the next free one; 0: any free port)",
    )
    p.add_argument("--html", metavar="FILE", help="write a standalone HTML replay and exit")
    p.add_argument(
        "--report", metavar="FILE", help="write a one-file HTML report (metrics, plots, replay)"
    )
    p.add_argument(
        "--window",
        metavar="T0,T1",
        type=window_type,
        default=None,
        help="simulated span to replay, s (default the whole run, at most its last 66 s)",
    )
    p.add_argument(
        "--speed",
        type=positive_float,
        default=1.0,
        help="simulated seconds per second of playback (default 1)",
    )
    p.add_argument("--fps", type=positive_float, default=30.0, help="animation frames per second")
    p.add_argument("--tool-frame", default=None, help="frame that leaves the trail")
    p.set_defaults(func=run)


#: File stems that say nothing about the run (``rbfnn run`` writes ``<out>/result.npz``).
_GENERIC_STEMS = {"result", "results", "res", "run", "out", "output", "data"}


def run_labels(files: list[str], results: list) -> list[str]:
    """Unique labels of the runs ``rbfnn view`` shows side by side.

    Each run is named by its controller (``meta["controller"]``, or its ``meta["row"]`` in
    ``rbfnn paper``'s runs); without one, by its file's stem, or by its folder when the stem
    says nothing (``ur5-pd/result.npz``: ``ur5-pd``). Runs that would share a label are named
    by their file or folder instead, then numbered.

    Parameters
    ----------
    files : list of str
        The result files, as given.
    results : list of rbfnn.Result
        What they hold, in the same order.

    Returns
    -------
    list of str
    """
    from ..viz.replay import result_label

    places = []
    for f in files:
        p = Path(f)
        folder = p.resolve().parent.name
        places.append(folder if folder and p.stem.lower() in _GENERIC_STEMS else p.stem)
    labels = [result_label(r) or place for r, place in zip(results, places, strict=True)]
    labels = [
        place if labels.count(label) > 1 else label
        for label, place in zip(labels, places, strict=True)
    ]
    out: list[str] = []
    for label in labels:
        name, k = label, 2
        while name in out:
            name, k = f"{label}-{k}", k + 1
        out.append(name)
    return out


def result_files(paths: list[str]) -> list[str]:
    """The result files that ``rbfnn view``'s arguments name, in order.

    A file is itself; a folder is its ``result.npz`` (what ``rbfnn run --out`` writes), or else
    its ``runs/*.npz`` by name (what ``rbfnn paper --out`` and the benchmarks write).

    Raises
    ------
    rbfnn.errors.ParameterError
        A folder with neither.
    """
    from ..errors import ParameterError

    out: list[str] = []
    for given in paths:
        p = Path(given)
        if not p.is_dir():
            out.append(given)  # Result.load says what is wrong with a bad file
        elif (p / "result.npz").is_file():
            out.append(str(p / "result.npz"))
        elif sorted((p / "runs").glob("*.npz")):
            out += [str(f) for f in sorted((p / "runs").glob("*.npz"))]
        else:
            raise ParameterError(
                f"{p}: a folder with no result.npz and no runs/*.npz; expected a folder written "
                "by rbfnn run or rbfnn paper (--out), or .npz result files."
            )
    return out


def run(args: argparse.Namespace) -> int:
    from ..io import prepare_output_options
    from ..result import Result
    from ..viz.replay import as_results, resolve_robot
    from .signals import honour_ctrl_c
    from .viewer import cli_warnings, replay_note

    prepare_output_options(args, "html", "report")  # before the replay is built (slow)
    files = result_files(args.results)
    loaded = [Result.load(f) for f in files]
    runs = as_results(dict(zip(run_labels(files, loaded), loaded, strict=True)))
    # A run's own locks (meta["locked"]) come back by themselves; --lock adds to them.
    robot = resolve_robot(args.robot, runs, lock_joints=args.lock, cli=True)
    replay = {
        "window": args.window,
        "speed": args.speed,
        "fps": args.fps,
        "tool_frame": args.tool_frame,
    }
    with cli_warnings():
        if args.html or args.report:
            from ..viz.api import replay_page

            # Built once: --html writes it, --report embeds the same replay.
            page = replay_page(runs, robot, **replay)
            if page[1].note:  # said when serving too: a file must not hide it either
                note = replay_note(page[1].note, window="--window", speed="--speed")
                print(f"Replay: {note}.", flush=True)
            if args.html:
                from ..io import write_text

                print(f"Wrote the replay to {write_text(args.html, page[0])}")
            if args.report:
                from ..viz.report import write_report

                p = write_report(args.report, runs, robot, replay=replay, prebuilt=page)
                print(f"Wrote the report to {p}")
            return 0
        from ..viz.api import view

        viewer = view(runs, robot, host=args.host, port=args.port, **replay)
        honour_ctrl_c()
        try:  # before the message: a Ctrl-C right after it must still close the viewer
            print("Serving; press Ctrl-C to stop.", flush=True)
            viewer.wait()
        except KeyboardInterrupt:
            pass
        finally:
            viewer.close()
    return 0
