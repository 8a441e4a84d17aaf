"""RBFNN-O on arms nobody tuned: the figures of issue 4.

    python benchmarks/arms.py [--out rbfnn-arms] [--duration 300] [--jobs 2]

With default settings (``rbfnn run``'s: a random Fourier reference within the limits, gains,
widths, learning rate and node count from :mod:`rbfnn.defaults`), 1 kHz control and 300 s of
learning, on UR5, Panda (7 DOF), Kinova (6 DOF, continuous joints) and a generated 12-joint
chain, it measures:

1. learning: RBFNN-O's MATE over the last period per joint, against PD's (the same gains
   without a feedforward); the targets are MATE <= 1e-3 rad on every joint and <= PD / 50;
2. unknown dynamics: 0.5 N m s/rad viscous friction on every joint and a 1 kg payload at the
   tool, in the plant only; MBFF's model is the URDF, so it knows neither; the target is
   RBFNN-O's MATE below MBFF's on every joint;
3. the PE level (Definition 1) of m = 10, 20, 40 K-means nodes against the smallest lattice of
   at least as many nodes, on the paper arm and on UR5.

It writes ``results.json``, ``results.md`` and ``runs/<arm>-<case>.npz`` into ``--out`` and
prints the tables. Every run is one ``rbfnn.experiment`` configuration, the same that
``rbfnn run --robot ARM --controller CTRL [--friction 0.5 --payload 1]`` executes.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

import numpy as np

import rbfnn
from rbfnn.commands.args import name_list
from rbfnn.experiment import ExperimentConfig, build, build_robot, build_trajectory
from rbfnn.io import write_json, write_text
from rbfnn.parallel import default_jobs, run_tasks

ARMS = ("ur5", "panda", "kinova", "chain12")
#: (case name, controller, plant additions)
CASES = (
    ("pd", "pd", {}),
    ("rbfnn-o", "rbfnn-o", {}),
    ("mbff-unknown", "mbff", {"viscous": 0.5, "payload": 1.0}),
    ("rbfnn-o-unknown", "rbfnn-o", {"viscous": 0.5, "payload": 1.0}),
)
MATE_TARGET = 1e-3
RATIO_TARGET = 50.0


def run_case(arm: str, case: str, controller: str, extra: dict, duration: float, seed: int | None,
             out: Path, progress) -> dict:  # fmt: skip
    """One run (in a worker process); saves its result and returns its figures."""
    import warnings

    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    cfg = ExperimentConfig(robot=arm, controller=controller, duration=duration, seed=seed, **extra)
    exp = build(cfg)
    t0 = time.perf_counter()
    res = exp.run(progress=progress, on_divergence="return")
    wall = time.perf_counter() - t0
    res.save(out / "runs" / f"{arm}-{case}.npz", compact=True)  # for the viewer, as rbfnn run
    m = exp.metrics_doc(res)
    c = exp.controller
    return {
        "arm": arm,
        "case": case,
        "controller": controller,
        "nv": exp.robot.nv,
        "nq": exp.robot.nq,
        "status": res.status,
        "wall_s": wall,
        "ticks": len(res.t),
        "window_s": exp.window,
        "MATE": m["MATE"],
        "MAAE": m["MAAE"],
        "RMS": m["RMS"],
        "K2": np.asarray(c.K2_).tolist() if hasattr(c, "K2_") else None,
        "m": int(c.rbf_.m) if hasattr(c, "rbf_") else None,
        "sigma": float(c.sigma_) if hasattr(c, "sigma_") else None,
        "trajectory": repr(exp.trajectory),
        "config": cfg.to_dict(),
    }


def seed_words(seed: int | None) -> str:
    """The reference of a table's runs, for its caption."""
    return "the checked default reference" if seed is None else f"reference seed {seed}"


def pe_tables(ms: list[int], seed: int | None) -> dict:
    """``rbfnn nodes`` on the paper arm and UR5: each node set with its own default width, and
    on the paper arm also with the paper's width 1.1 for every set (how the comparison depends
    on the width)."""
    from rbfnn.commands.nodes import node_table

    out = {}
    for arm, sigma in (("paper_2dof", None), ("paper_2dof", 1.1), ("ur5", None)):
        cfg = ExperimentConfig(robot=arm, seed=seed)
        robot = build_robot(cfg)
        traj = build_trajectory(cfg, robot)
        key = arm if sigma is None else f"{arm} (sigma = {sigma:g})"
        out[key] = node_table(robot, traj, ms, dt=cfg.control_dt, sigma=sigma)
    return out


def fmt(x: float) -> str:
    return f"{x:.2e}"


def markdown(runs: list[dict], pe: dict, settings: dict) -> str:
    by = {(r["arm"], r["case"]): r for r in runs}
    lines = [
        f"Default settings, {settings['rate']:g} Hz, {settings['duration']:g} s, "
        f"{seed_words(settings['seed'])}; MATE over the last period (rad).",
        "",
        "### Learning on every arm",
        "",
        "| arm | nv (nq) | PD max MATE | RBFNN-O max MATE | RBFNN-O <= 1e-3 on every joint | "
        "PD / RBFNN-O (worst joint) | wall per run (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm in settings["arms"]:
        pd, net = by.get((arm, "pd")), by.get((arm, "rbfnn-o"))
        if not (pd and net):
            continue
        ratio = min(p / n for p, n in zip(pd["MATE"], net["MATE"], strict=True))
        ok = max(net["MATE"]) <= MATE_TARGET
        lines.append(
            f"| {arm} | {net['nv']} ({net['nq']}) | {fmt(max(pd['MATE']))} | "
            f"{fmt(max(net['MATE']))} | {'yes' if ok else 'NO'} | {ratio:.0f} | "
            f"{net['wall_s']:.1f} |"
        )
    lines += [
        "",
        "Per joint (rad):",
        "",
    ]
    for arm in settings["arms"]:
        for case in ("pd", "rbfnn-o"):
            r = by.get((arm, case))
            if r:
                lines.append(f"- {arm} {case}: " + ", ".join(fmt(x) for x in r["MATE"]))
    lines += [
        "",
        "### Unknown dynamics (0.5 N m s/rad viscous friction and a 1 kg payload in the plant "
        "only)",
        "",
        "| arm | MBFF max MATE | RBFNN-O max MATE | RBFNN-O below MBFF on every joint | "
        "smallest MBFF / RBFNN-O |",
        "|---|---|---|---|---|",
    ]
    for arm in settings["arms"]:
        mb, net = by.get((arm, "mbff-unknown")), by.get((arm, "rbfnn-o-unknown"))
        if not (mb and net):
            continue
        below = all(n < b for n, b in zip(net["MATE"], mb["MATE"], strict=True))
        ratio = min(b / n for b, n in zip(mb["MATE"], net["MATE"], strict=True))
        lines.append(
            f"| {arm} | {fmt(max(mb['MATE']))} | {fmt(max(net['MATE']))} | "
            f"{'yes' if below else 'NO'} | {ratio:.1f} |"
        )
    lines += [
        "",
        "### PE level: K-means nodes against the smallest lattice with at least as many",
        "",
        "| arm | nodes | m | sigma | PE level (s) | fill distance | separation distance |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm, rows in pe.items():
        for r in rows:
            lines.append(
                f"| {arm} | {r['kind']} | {r['m']} | {r['sigma']:.3g} | {r['pe_level']:.3e} | "
                f"{r['fill_distance']:.3g} | {r['separation_distance']:.3g} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-arms", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per run")
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the Fourier references (default: each arm's checked default)",
    )
    p.add_argument("--arms", type=name_list, default=",".join(ARMS), help="comma-separated arms")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument("--no-pe", action="store_true", help="skip the PE-level tables")
    args = p.parse_args(argv)
    out = Path(args.out)
    arms = args.arms
    jobs = args.jobs or min(2, default_jobs())
    tasks = [
        functools.partial(run_case, arm, case, ctrl, extra, args.duration, args.seed, out)
        for arm in arms
        for case, ctrl, extra in CASES
    ]
    t0 = time.perf_counter()
    runs = run_tasks(tasks, jobs, total=len(tasks) * args.duration, label="arms")
    wall = time.perf_counter() - t0
    pe = {} if args.no_pe else pe_tables([10, 20, 40], args.seed)
    settings = {
        "arms": arms,
        "duration": args.duration,
        "rate": 1000.0,
        "seed": args.seed,
        "jobs": jobs,
        "wall_s": wall,
        "rbfnn": rbfnn.__version__,
    }
    write_json(out / "results.json", {"settings": settings, "runs": runs, "pe": pe})
    text = markdown(runs, pe, settings)
    write_text(out / "results.md", text)
    print(text)
    walls = sorted(r["wall_s"] for r in runs)
    print(
        f"{len(runs)} runs of {args.duration:g} s on {jobs} worker(s) in {wall:.0f} s; median "
        f"wall per run {walls[len(walls) // 2]:.1f} s. Wrote {out}/results.json, results.md, "
        "runs/."
    )
    failed = [f"{r['arm']}-{r['case']}" for r in runs if r["status"] != "success"]
    if failed:
        print(f"runs that did not finish: {failed}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
