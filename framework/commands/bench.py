"""``rbfnn bench``: speed against Pinocchio's ABA, the paper's split of time, scaling with n."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .args import positive_float, positive_int

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    bp = sub.add_parser("bench", help="benchmarks: speed, the paper's split of time, scaling")
    bsub = bp.add_subparsers(dest="bench", metavar="BENCH", required=True)

    sp = bsub.add_parser(
        "speed",
        help="time per step against Pinocchio's ABA, controller latency, batched throughput",
        description="Measures, side by side in one process and as medians over interleaved "
        "rounds: Pinocchio's ABA alone, one closed-loop 1 kHz control step (RK4 and "
        "semi-implicit Euler) on UR5 and Panda, the RBFNN-O controller call alone (p50, p99), "
        "batched against sequential throughput, and the paper experiment end to end. Prints "
        "ratios. If mujoco is installed, MuJoCo's Python stepping loop on the same arm too.",
    )
    sp.add_argument("--rounds", type=positive_int, default=5, help="interleaved rounds")
    sp.add_argument("--seconds", type=positive_float, default=1.0,
                    help="simulated seconds per step measurement")
    sp.add_argument("--batch", type=positive_int, default=64, help="batch size")
    sp.add_argument("--no-paper", action="store_true", help="skip the paper experiment")
    sp.add_argument("--json", default=None, metavar="FILE", help="write the figures as JSON")
    sp.set_defaults(func=_speed)

    pp = bsub.add_parser(
        "paper",
        help="the paper experiment with its split of time",
        description="Runs `rbfnn paper`'s simulations (no figures) and prints where the time "
        "goes: K-means, the reference and feature precomputation, the simulation loops.",
    )
    pp.add_argument("--duration", type=positive_float, default=2000.0)
    pp.add_argument("--jobs", type=positive_int, default=None)
    pp.add_argument("--json", default=None, metavar="FILE")
    pp.set_defaults(func=_paper)


def _speed(args: argparse.Namespace) -> int:
    from ..bench.speed import format_speed, measure_speed
    from ..io import write_json

    fig = measure_speed(rounds=args.rounds, seconds=args.seconds, batch=args.batch,
                        paper=not args.no_paper)
    print(format_speed(fig))
    if args.json:
        write_json(Path(args.json), fig)
        print(f"wrote {args.json}")
    return 0


def _paper(args: argparse.Namespace) -> int:
    from ..io import write_json
    from ..paper import run_paper

    run = run_paper(duration=args.duration, jobs=args.jobs, progress=False)
    tm = run.timing
    print(f"K-means (20 clusters, 100 restarts, 6300 samples): {tm['kmeans_s']:.2f} s")
    for g in tm["groups"]:
        print(f"lockstep batch [{', '.join(g['rows'])}]: {g['ticks']:,} ticks; loop "
              f"{g['loop_s']:.2f} s, of which reference and features {g['precompute_s']:.2f} s "
              f"({g['loop_s'] / g['ticks'] * 1e6 * len(g['rows']):.1f} us per tick of the batch)")
    print(f"all simulations: {tm['simulate_s']:.2f} s wall on {tm['jobs']} worker(s)")
    if args.json:
        write_json(Path(args.json), tm)
        print(json.dumps({"written": args.json}))
    return 0
