"""``rbfnn arm`` and ``rbfnn control``: the arm and its controller in two processes, on the
wall clock (:mod:`rbfnn.realtime`).

``rbfnn arm --robot ARM [plant, sensing and actuation options] --listen 127.0.0.1:PORT`` steps
the plant in real time behind a UDP socket. ``rbfnn control --robot ARM --controller NAME
[reference options]`` keeps its pace; ``--arm spawn`` (the default) starts the arm itself.
Both take the options of ``rbfnn run``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["register", "arm", "control"]


def _listen(text: str) -> tuple[str, int]:
    from ..realtime.control import parse_address

    try:
        return parse_address(text, "--listen", any_port=True)
    except Exception as exc:  # argparse shows the message on one line
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(sub: argparse._SubParsersAction) -> None:
    from ..realtime.arm import EXIT_AFTER
    from . import run as run_cmd
    from .args import positive_float

    pa = sub.add_parser(
        "arm",
        help="a simulated arm on the wall clock, behind a UDP socket (for rbfnn control)",
        description="Step the plant at the control rate in real time. Each tick it sends the "
        "measured state and applies the newest command received in time; a missed command is "
        "re-applied up to 20 times in a row, then the arm brakes and is faulted until a "
        "recovery request.",
    )
    run_cmd.add_arguments(pa)
    g = pa.add_argument_group("link")
    g.add_argument(
        "--listen",
        type=_listen,
        default=("127.0.0.1", 7000),
        help="HOST:PORT to listen on (default 127.0.0.1:7000; port 0: any free)",
    )
    g.add_argument("--allow-remote", action="store_true", help="listen on a non-loopback address")
    g.add_argument(
        "--clock",
        choices=("real", "virtual"),
        default="real",
        help="real: the wall clock; virtual: wait for each command (lockstep)",
    )
    g.add_argument(
        "--exit-after",
        type=positive_float,
        default=EXIT_AFTER,
        metavar="S",
        help=f"exit when no controller was heard for S s (default {EXIT_AFTER:g})",
    )
    g.add_argument("--from-config", default=None, metavar="FILE",
                   help="the configuration as JSON (a run.json's 'config', as rbfnn control "
                   "passes it to the arm it spawns), instead of the options")  # fmt: skip
    pa.set_defaults(func=arm)

    pc = sub.add_parser(
        "control",
        help="a controller that keeps an arm's pace (rbfnn arm), in another process",
        description="Receive the arm's state, run the controller at the arm's time, send the "
        "command; by default against an arm it spawns. Writes result.npz, metrics.json "
        "(merged with the spawned arm's true state), timing.json and run.json.",
    )
    run_cmd.add_arguments(pc)
    g = pc.add_argument_group("link")
    g.add_argument(
        "--arm",
        default="spawn",
        metavar="HOST:PORT",
        help="the arm's address, or 'spawn' (default): start a local rbfnn arm",
    )
    g.add_argument(
        "--clock",
        choices=("real", "virtual"),
        default="real",
        help="the spawned arm's clock (virtual: lockstep)",
    )
    g.add_argument(
        "--recover",
        action="store_true",
        help="ask a faulted arm to recover and go on (else the run ends there)",
    )
    g.add_argument(
        "--resume",
        default=None,
        metavar="DIR",
        help="start from the newest good checkpoint in DIR (an earlier run's "
        "OUT/checkpoints), after a run-in onto the reference at its phase; with --arm, "
        "the arm its crash left faulted is recovered and run in from where it stands",
    )
    g.add_argument("--check", action="store_true",
                   help="a communication test: 10 s of exchanges, no controller; prints the "
                   "success rate and the latencies")  # fmt: skip
    pc.set_defaults(func=control)


def _config(args: argparse.Namespace):
    from ..experiment import ExperimentConfig
    from . import run as run_cmd

    if getattr(args, "from_config", None):
        from ..errors import ParameterError

        try:
            doc = json.loads(Path(args.from_config).read_text())
        except (OSError, ValueError) as exc:
            raise ParameterError(f"--from-config {args.from_config}: {exc}") from None
        return ExperimentConfig.from_dict(doc.get("config", doc))
    return run_cmd.config_from_args(args)


def arm(args: argparse.Namespace) -> int:
    from ..realtime.session import serve_arm
    from .signals import honour_ctrl_c

    honour_ctrl_c()  # it runs for --duration or until Ctrl-C
    config = _config(args)

    def announce(host: str, port: int) -> None:
        print(f"rbfnn arm: listening on {host}:{port}", flush=True)

    out = Path(args.out) if args.out else None
    log = serve_arm(config, args.listen, clock=args.clock, allow_remote=args.allow_remote,
                    out=out, announce=announce, exit_after=args.exit_after)  # fmt: skip
    c = log.counters
    print(f"rbfnn arm: {c['ticks']} ticks, {c['missed']} missed, {c['late']} late, "
          f"{sum(c['refused'].values())} refused; stopped: {c['stop']}", flush=True)  # fmt: skip
    return 0


def _live(bar: Any):
    last = [time.perf_counter()]

    def show(t: float, seq, compute) -> None:
        now = time.perf_counter()
        if now - last[0] < 0.5:
            return
        last[0] = now
        gaps = int((seq[-1] - seq[0] + 1) - len(seq)) if len(seq) else 0
        print(f"\r  t = {t:8.2f} s  worst compute {compute.max() * 1e6:7.1f} us  "
              f"states missed (last 100) {gaps:3d}", end="", file=bar, flush=True)  # fmt: skip

    return show


def control(args: argparse.Namespace) -> int:
    from ..realtime.control import parse_address
    from ..realtime.session import control as run_control
    from .signals import honour_ctrl_c

    honour_ctrl_c()  # Ctrl-C ends the run, which is then written
    if args.check:
        return _check(args)
    config = _config(args)
    where = None if args.arm == "spawn" else parse_address(args.arm)
    name = f"{Path(str(config.robot)).stem}-{config.controller}"
    out = Path(args.out) if args.out else Path("rbfnn-control") / name
    live = None if args.quiet else _live(sys.stderr)
    resume = None if args.resume is None else Path(args.resume)
    outcome = run_control(config, arm=where, clock=args.clock, out=out, recover=args.recover,
                          live=live, resume=resume)  # fmt: skip
    if live is not None:
        print(file=sys.stderr)
    print_timing(outcome.timing)
    figure = None
    if outcome.arm is not None:
        from ..plots import timing_figure
        from ..realtime.protocol import RUNNING

        a = outcome.arm
        last = int(outcome.control.seq[-1]) if len(outcome.control.seq) else -1
        keep = (a.mode == RUNNING) & (a.seq <= last)
        figure = timing_figure(a.t[keep], a.round_trip[keep], outcome.control.compute,
                               config.control_dt, out / "timing.png")  # fmt: skip
    if outcome.result is not None and len(outcome.result.t):
        m = json.loads((out / "metrics.json").read_text())
        print(f"  worst joint's MATE over the last period: {max(m['MATE']):.3e} rad "
              f"(trend: {m['trend']['state']})")  # fmt: skip
    for ev in outcome.control.events:
        print(f"  t = {ev['t']:.3f} s: {ev['event']}: {ev['detail']}")
    from .run import print_clearance, print_guard, print_supervisor

    print_guard(outcome.guard)
    print_supervisor(outcome.supervisor)
    print_clearance(outcome.clearance)
    print(
        f"Wrote {out}/timing.json, run.json"
        + (", result.npz, metrics.json" if outcome.result is not None else "")
        + (", timing.png" if figure is not None else "")
    )
    return 0


def print_timing(timing: dict[str, Any]) -> None:
    """The timing report in a few lines."""
    if "success_rate" in timing:
        rt = timing["round_trip_us"]
        print(f"  {timing['ticks']} ticks, {100 * timing['success_rate']:.3f} % answered in "
              f"time; missed {timing['missed']}, late {timing['late']}, refused "
              f"{sum(timing['arm_refused'].values())}")  # fmt: skip
        print(f"  round trip (us): p50 {rt['p50']:.0f}, p99 {rt['p99']:.0f}, p99.9 "
              f"{rt['p999']:.0f}, max {rt['max']:.0f}; arm scheduling "
              f"{timing['scheduling'].get('policy', 'default')}")  # fmt: skip
        late = timing.get("arm_late")
        if late and late["ticks"]:
            # The simulated arm's own lateness, which a hardware arm's clock does not have.
            print(f"  the arm itself sent {late['ticks']} states over half a period late "
                  f"({late['missed']} of them missed; its clock slipped)")  # fmt: skip
    steal = timing.get("host_steal")
    if steal is not None and steal["s"] > 0:
        print(steal_line(steal["s"], steal["share"]))
    print(f"  stopped: {timing.get('stop', '')}")
    c = timing["compute_us"]
    print(
        f"  controller compute (us): p50 {c['p50']:.0f}, p99 {c['p99']:.0f}, p99.9 "
        f"{c['p999']:.0f}, max {c['max']:.0f}"
    )


def steal_line(s: float, share: float) -> str:
    """The report's line on the CPU time ``s`` (its ``share``) the machine's host took."""
    return (f"  the machine's host took {s:.2f} s of its CPU time meanwhile "
            f"({100 * share:.2f} %; a virtual CPU that does not run answers no state)")  # fmt: skip


def _check(args: argparse.Namespace) -> int:
    """10 s of exchanges against an arm, answered with its braking law (no controller)."""
    from ..experiment import build_robot
    from ..realtime.arm import brake_torque
    from ..realtime.control import ArmLink, parse_address
    from ..realtime.protocol import RUNNING
    from ..realtime.session import (
        load_arm_log,
        quantiles_us,
        spawn_arm,
        steal_seconds,
        steal_share,
        steal_since,
    )

    config = _config(args).replace(duration=10.0)
    robot = build_robot(config)
    out = Path(args.out) if args.out else Path("rbfnn-control") / f"{config.robot}-check"
    proc = None
    if args.arm == "spawn":
        proc, where = spawn_arm(config, out / "arm", clock="real", extra=0.0)
    else:
        where = parse_address(args.arm)
    import gc

    from ..realtime.arm import CONTROL_PRIORITY, realtime_scheduling

    sched = realtime_scheduling(priority=CONTROL_PRIORITY)
    gc.disable()
    link = ArmLink(robot, where)
    start = robot.neutral()
    link.hello(robot.angles(start[None])[0])
    lim = robot.effort_limit
    n = 0
    steal0, wall0 = steal_seconds(), time.perf_counter()
    while True:
        rec = link.receive(2.0)
        if rec is None:
            break
        q, v = rec["q"], rec["v"]
        link.command(int(rec["seq"]), float(rec["t"]), brake_torque(robot, q, v, start, lim))
        n += int(rec["mode"]) == RUNNING
    link.close()
    steal = steal_since(steal0, wall0)
    if proc is None:
        print(f"  {n} states answered")
        return 0
    proc.wait(timeout=30)
    log = load_arm_log(out / "arm")
    running = log.mode == RUNNING
    rt = log.round_trip[running]
    q = quantiles_us(rt)
    print(
        f"rbfnn control --check: {int(running.sum())} ticks, "
        f"{100 * float(np.isfinite(rt).mean()):.3f} % answered in time"
    )
    print(
        f"  round trip (us): p50 {q['p50']:.0f}, p99 {q['p99']:.0f}, p99.9 {q['p999']:.0f}, "
        f"max {q['max']:.0f}; scheduling: arm {log.scheduling.get('policy', 'default')}, "
        f"this end {sched['policy']}"
    )
    if steal is not None:
        print(steal_line(steal["s"], steal_share(steal)))
    return 0
