"""``rbfnn sweep SWEEP.toml``: a grid of experiments, resumable, locally or on Dask."""

from __future__ import annotations

import argparse
from pathlib import Path

from .args import positive_int

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    sp = sub.add_parser(
        "sweep",
        help="run a grid of experiments (e.g. m x sigma x Gamma), resumable",
        description="Runs every point of the sweep file's [grid] on the [experiment] it "
        "describes (see rbfnn.sweep for the format). Each run's metrics are written to "
        "OUT/runs/<id>.json as soon as it (with --batch, its batch) finishes; a sweep started "
        "again skips the runs it "
        "has. Ends with OUT/summary.csv and OUT/heatmap.png of MATE over the grid.",
    )
    sp.add_argument("spec", metavar="SWEEP.toml", help="the sweep file")
    sp.add_argument(
        "--out", default=None, help="output folder (default: the sweep file's name without .toml)"
    )
    sp.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        help="local worker processes (default: the available cores)",
    )
    sp.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on this Dask scheduler's workers instead",
    )
    sp.add_argument(
        "--retries",
        type=int,
        default=2,
        help="Dask retries of a run (or batch) whose worker died (default 2)",
    )
    sp.add_argument(
        "--batch",
        type=positive_int,
        default=1,
        help="step up to this many runs that share robot, locked joints, duration, rate, "
        "substeps and integrator together in one lockstep batch (rbfnn.batch; locally no more "
        "than it takes to give every worker a batch), written and retried together; default 1",
    )
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ..io import prepare_output_dir
    from ..plots import sweep_heatmap
    from ..sweep import load_spec, run_sweep

    spec = load_spec(args.spec, robots_here=args.scheduler is None)
    out = Path(args.out) if args.out else Path(args.spec).with_suffix("")
    prepare_output_dir(out, "--out")  # before the runs
    records = run_sweep(
        spec,
        out,
        jobs=args.jobs,
        scheduler=args.scheduler,
        retries=args.retries,
        batch=args.batch,
        progress=not args.quiet,
        heatmap=sweep_heatmap,
    )
    ok = [r for r in records if r["status"] == "success"]
    best = min(ok, key=lambda r: max(r["metrics"]["MATE"]), default=None)
    heat = out / "heatmap.png"  # written only when some run has a finite MATE
    print(
        f"{len(ok)} of {len(records)} runs succeeded; summary in {out / 'summary.csv'}"
        + (f", heatmap in {heat}" if heat.is_file() else "")
    )
    if best is not None:
        print(
            f"lowest MATE (max over joints) {max(best['metrics']['MATE']):.3g} rad at "
            + ", ".join(f"{k}={v}" for k, v in best["point"].items())
        )
    failed = [r for r in records if r["status"] != "success"]
    for r in failed[:5]:
        print(f"  {r['status']}: {r['point']}: {r['message'][:200]}")
    return 0 if not failed else 1
