"""The ``rbfnn`` command line.

Every documented error (:class:`rbfnn.errors.RbfnnError`) becomes one line on stderr and exit
code 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from .errors import RbfnnError

__all__ = ["main", "build_parser"]


def _positive_float(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not x > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return x


def _positive_int(text: str) -> int:
    try:
        x = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if x < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return x


# --------------------------------------------------------------------------------- paper
def _cmd_paper(args: argparse.Namespace) -> int:
    from .paper import EXTRA_ROWS, PAPER_ROWS, PUBLISHED, format_table, run_paper, write_outputs

    out = Path(args.out)
    t0 = time.perf_counter()
    run = run_paper(duration=args.duration, jobs=args.jobs, progress=not args.quiet)
    doc = write_outputs(run, out, figures=not args.no_figures)
    rows = PAPER_ROWS + EXTRA_ROWS
    print()
    print(f"Table I, {run.settings['window'][0]:g}-{run.settings['window'][1]:g} s "
          "(published numbers beside the framework's, correct physics):")
    print(format_table({"published": PUBLISHED, "rbfnn": run.metrics}, rows))
    tm = run.timing
    print(f"\nSimulated {tm['ticks']:,} control ticks ({len(rows)} runs) in "
          f"{tm['simulate_s']:.2f} s wall on {tm['jobs']} worker(s); K-means "
          f"{tm['kmeans_s']:.2f} s; total {time.perf_counter() - t0:.2f} s.")
    bad = [r for r, m in run.metrics.items() if m.get("status") != "success"]
    if bad:
        print(f"warning: runs that did not finish: {bad}", file=sys.stderr)
    print(f"Wrote {out / 'results.json'}, {out / 'table.md'}"
          + (f" and {len(doc.get('figures', []))} figures" if not args.no_figures else "")
          + f" into {out}/")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rbfnn`` (one sub-command per task)."""
    p = argparse.ArgumentParser(
        prog="rbfnn",
        description="Adaptive feedforward RBF neural-network control (RBFNN-O) and baselines "
                    "for robot arms loaded from URDF.",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    pp = sub.add_parser("paper", help="run the paper's experiment (Table I, Figs. 1, 3-7)")
    pp.add_argument("--out", default="rbfnn-paper", help="output folder (default ./rbfnn-paper)")
    pp.add_argument("--duration", type=_positive_float, default=2000.0,
                    help="simulated seconds (default 2000, as in the paper)")
    pp.add_argument("--jobs", type=_positive_int, default=None,
                    help="worker processes (default: the available cores)")
    pp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    pp.add_argument("--quiet", action="store_true", help="no progress bar")
    pp.set_defaults(func=_cmd_paper)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rbfnn`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RbfnnError as exc:
        if args.debug:
            raise
        print(f"rbfnn: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rbfnn: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


