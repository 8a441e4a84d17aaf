"""``rbfnn paper``: the paper's experiment, Table I and the figures."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .args import positive_float, positive_int

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    pp = sub.add_parser(
        "paper",
        help="run the paper's experiment (Table I, Figs. 1, 3-7)",
        description="The paper's Section VI experiment on the bundled 2-DOF arm with correct "
        "physics: PID, MBFF, RBFNN-L and RBFNN-O for 2000 s at 0.01 s, plus two rows "
        "not in the paper (computed torque, MBFF averaged over the hold interval).",
    )
    pp.add_argument("--out", default="rbfnn-paper", help="output folder (default ./rbfnn-paper)")
    pp.add_argument(
        "--duration",
        type=positive_float,
        default=2000.0,
        help="simulated seconds (default 2000, as in the paper)",
    )
    pp.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help="worker processes (default: the available cores, at most 2 are used)",
    )
    pp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    pp.add_argument("--quiet", action="store_true", help="no progress bar")
    pp.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..paper import EXTRA_ROWS, PAPER_ROWS, PUBLISHED, format_table, run_paper, write_outputs

    out = Path(args.out)
    t0 = time.perf_counter()
    result = run_paper(duration=args.duration, jobs=args.jobs, progress=not args.quiet)
    doc = write_outputs(result, out, figures=not args.no_figures)
    w = result.settings["window"]
    print()
    print(
        f"Table I, {w[0]:g}-{w[1]:g} s: the paper's published numbers beside the framework's "
        "(correct physics)."
    )
    print(format_table({"published": PUBLISHED, "rbfnn": result.metrics}, PAPER_ROWS + EXTRA_ROWS))
    tm = result.timing
    print()
    for g in tm["groups"]:
        print(
            f"  {', '.join(g['rows'])}: {g['ticks']:,} control ticks, simulation loop "
            f"{g['loop_s']:.2f} s"
        )
    print(
        f"Simulation {tm['simulate_s']:.2f} s wall on {tm['jobs']} worker(s); K-means "
        f"{tm['kmeans_s']:.2f} s; everything {time.perf_counter() - t0:.2f} s."
    )
    bad = [r for r, m in result.metrics.items() if m.get("status") != "success"]
    if bad:
        print(f"warning: runs that did not finish: {bad}", file=sys.stderr)
    figs = f", {len(doc['figures'])} figures" if "figures" in doc else ""
    print(f"Wrote results.json, table.md{figs} and runs/ into {out}/")
    return 0
