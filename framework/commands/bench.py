"""``rbfnn bench``: speed against Pinocchio's ABA, the paper's split of time, scaling with n."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .args import int_list, name_list, paper_duration, positive_float, positive_int

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    bp = sub.add_parser("bench", help="benchmarks: speed, the paper's split of time, scaling")
    bsub = bp.add_subparsers(dest="bench", metavar="BENCH", required=True)

    sp = bsub.add_parser(
        "speed",
        help="time per step against Pinocchio's ABA, controller latency, batched throughput",
        description="Measures, side by side in one process and as medians over interleaved "
        "rounds: Pinocchio's ABA alone, one closed-loop 1 kHz control step (RK4 and "
        "semi-implicit Euler) on UR5 and Panda, the RBFNN-O controller call alone (p50, p99 "
        "of each round's 20,000 calls of one closed loop), Driver.update paced at the control "
        "rate and unpaced, a B-run batch against one of its runs alone in the same round, and "
        "the paper experiment end to end. Prints ratios. If "
        "mujoco or drake is installed (the peers extra), their Python stepping loops with the "
        "same PD controller on the same arm too, in the same rounds.",
    )
    sp.add_argument("--rounds", type=positive_int, default=5, help="interleaved rounds")
    sp.add_argument(
        "--seconds", type=positive_float, default=1.0, help="simulated seconds per step measurement"
    )
    sp.add_argument("--batch", type=positive_int, default=64, help="batch size")
    sp.add_argument("--no-paper", action="store_true", help="skip the paper experiment")
    sp.add_argument("--json", default=None, metavar="FILE", help="write the figures as JSON")
    sp.set_defaults(func=_speed)

    sc = bsub.add_parser(
        "scaling",
        help="node count, memory, step cost and tracking against the number of joints",
        description="On generated n-joint chains and on real arms at their own n: K-means "
        "with m = 20 and m = 50 against the lattice with 3 levels per input. The lattice is "
        "run while its centres and weights fit the memory budget and it has at most 2,000,000 "
        "nodes; past either, its node count and memory are still reported, with feasible = "
        "false. A scheme of more than 10,000 nodes whose run would take longer than "
        "--time-budget is timed on 1000 ticks and has no MATE. The runs to convergence run "
        "on --jobs worker processes; then every scheme is timed in one process, with no "
        "worker running. Writes DIR/scaling.csv, DIR/scaling.md and log-scale PNG plots.",
    )
    sc.add_argument(
        "--dofs",
        type=int_list,
        default=[2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64],
        help="chain sizes (default 2,3,4,6,8,12,16,24,32,48,64)",
    )
    sc.add_argument(
        "--arms",
        type=name_list,
        default="ur5,panda,kinova",
        help="real arms at their own n (comma-separated registry names; '' none)",
    )
    sc.add_argument(
        "--periods",
        type=positive_float,
        default=10.0,
        help="periods of learning before MATE is taken (default 10)",
    )
    sc.add_argument("--rate", type=positive_float, default=1000.0, help="control rate, Hz")
    sc.add_argument(
        "--budget-gib",
        type=positive_float,
        default=8.0,
        help="memory budget for a scheme's centres and weights (default 8 GiB)",
    )
    sc.add_argument(
        "--time-budget",
        type=positive_float,
        default=60.0,
        help="seconds of simulation a large scheme's row may take before it is only timed on "
        "a short run (default 60)",
    )
    sc.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help="worker processes for the runs to convergence (default: the available cores)",
    )
    sc.add_argument("--quiet", action="store_true", help="no progress bar")
    sc.add_argument("--out", default="rbfnn-scaling", help="output folder")
    sc.set_defaults(func=_scaling)

    pp = bsub.add_parser(
        "paper",
        help="the paper experiment with its split of time",
        description="Runs `rbfnn paper`'s simulations (no figures) and prints where the time "
        "goes: K-means, the reference and feature precomputation, the simulation loops.",
    )
    pp.add_argument(
        "--duration",
        type=paper_duration,
        default=2000.0,
        help="simulated seconds, at least 0.01 (as in the paper)",
    )
    pp.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help="2 runs the extra rows in a second worker (default 1)",
    )
    pp.add_argument("--json", default=None, metavar="FILE", help="write the timing as JSON")
    pp.set_defaults(func=_paper)


def _speed(args: argparse.Namespace) -> int:
    from ..bench.speed import format_speed, measure_speed
    from ..io import prepare_output_options, write_json

    prepare_output_options(args, "json")  # before the measurements
    fig = measure_speed(
        rounds=args.rounds, seconds=args.seconds, batch=args.batch, paper=not args.no_paper
    )
    print(format_speed(fig))
    if args.json:
        write_json(Path(args.json), fig)
        print(f"wrote {args.json}")
    return 0


def _scaling(args: argparse.Namespace) -> int:
    from ..bench.scaling import fit_exponent, run_scaling, scaling_markdown, to_csv
    from ..io import prepare_output_dir, write_text
    from ..plots import scaling_figures

    out = prepare_output_dir(args.out, "--out")  # before the runs
    budget = args.budget_gib * 2**30
    rows = run_scaling(
        args.dofs,
        arms=args.arms,
        periods=args.periods,
        rate=args.rate,
        budget=budget,
        time_budget=args.time_budget,
        jobs=args.jobs,
        progress=not args.quiet,
    )
    write_text(out / "scaling.csv", to_csv(rows))
    md = scaling_markdown(rows)
    write_text(out / "scaling.md", md)
    plots = scaling_figures(rows, out, budget)
    print(md)
    print(f"fitted growth of the RBFNN-O step: n^{fit_exponent(rows):.2f}")
    print(f"wrote scaling.csv, scaling.md and {len(plots)} plots into {out}/")
    return 0


def _paper(args: argparse.Namespace) -> int:
    from ..io import prepare_output_options, write_json
    from ..paper import run_paper

    prepare_output_options(args, "json")  # before the runs
    run = run_paper(duration=args.duration, jobs=args.jobs, progress=False)
    tm = run.timing
    print(f"K-means (20 clusters, 100 restarts, 6300 samples): {tm['kmeans_s']:.2f} s")
    for g in tm["groups"]:
        print(
            f"lockstep batch [{', '.join(g['rows'])}]: {g['ticks']:,} ticks; loop "
            f"{g['loop_s']:.2f} s, of which reference and features {g['precompute_s']:.2f} s "
            f"({g['loop_s'] / g['ticks'] * 1e6 * len(g['rows']):.1f} us per tick of the batch)"
        )
    print(f"all simulations: {tm['simulate_s']:.2f} s wall on {tm['jobs']} worker(s)")
    if args.json:
        write_json(Path(args.json), tm)
        print(json.dumps({"written": args.json}))
    return 0
