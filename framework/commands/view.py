"""``rbfnn view``: replay saved results in Meshcat, or write them as HTML."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    from ..viz.cli import port_type, window_type
    from ..viz.server import DEFAULT_HOST, DEFAULT_PORT, tunnel_command
    from .args import name_list, positive_float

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
    p.add_argument("results", nargs="+", metavar="RESULT", help="saved result files (.npz)")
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
        help="comma-separated joints to lock at 0 when --robot is a URDF (e.g. fingers)",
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


def run(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..result import Result
    from ..viz.cli import cli_warnings
    from ..viz.replay import as_results, resolve_robot

    results = {}
    for f in args.results:
        res = Result.load(f)
        name = Path(f).stem
        while name in results:
            name += "_"
        results[name] = res
    runs = as_results(results)
    robot = args.robot
    if robot is not None and args.lock:
        from .. import robots

        robot = robots.load(robot, lock_joints=args.lock)
    elif args.lock:
        raise ParameterError("--lock needs --robot (a URDF path or name).")
    robot = resolve_robot(robot, runs)
    replay = {
        "window": args.window,
        "speed": args.speed,
        "fps": args.fps,
        "tool_frame": args.tool_frame,
    }
    with cli_warnings():
        if args.html or args.report:
            page = None  # replay_page's (page, info, recorder): the report embeds the same one
            if args.html:
                from ..io import write_text
                from ..viz.api import replay_page

                page = replay_page(runs, robot, **replay)
                print(f"Wrote the replay to {write_text(args.html, page[0])}")
            if args.report:
                from ..viz.report import write_report

                p = write_report(args.report, runs, robot, replay=replay, prebuilt=page)
                print(f"Wrote the report to {p}")
            return 0
        from ..viz.api import view

        viewer = view(runs, robot, host=args.host, port=args.port, **replay)
        print("Serving; press Ctrl-C to stop.", flush=True)
        try:
            viewer.wait()
        except KeyboardInterrupt:
            pass
        finally:
            viewer.close()
    return 0
