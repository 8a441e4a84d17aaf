"""Tool paths a user brings: the tables and the figure of docs/references.md.

    python benchmarks/references.py [--out rbfnn-references] [--duration 300] [--jobs 2]
                                    [--doc docs/references.md] [--figure docs/references.png]

Each arm of ``--arms`` traces a circle of radius ``--radius`` and a figure eight of that
half-width with its tool frame, at a ``--period`` s period, under PD and RBFNN-O with ``rbfnn
run``'s defaults (the same runs as ``rbfnn run --robot ARM --trajectory circle --period 4
--controller CTRL``). Per run: the worst joint's MATE over the last period, the tool's largest
distance from its path over that period (mm), and how far the reference itself is from the
path. ``--doc`` rewrites the table of that page (between its ``<!-- tables -->`` markers);
``--figure`` draws the first arm's circle with the tool of both controllers over the first and
the last period. Then the recorded case: one cycle of each arm's default reference sampled at
100 Hz with 1e-4 rad of white noise, written as a CSV (``OUT/ARM_cycle.csv``), and RBFNN-O on
it beside RBFNN-O on the original; and the waypoint case: the tool through the corners of a
0.1 m square (``OUT/ARM_square.csv``) at 0.1 m/s, under PD and RBFNN-O.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from rbfnn.bench.pages import rewrite_tables
from rbfnn.commands.args import name_list, positive_float
from rbfnn.errors import RbfnnError
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.parallel import default_jobs, run_tasks
from rbfnn.trajectories.toolpath import frame_positions

SHAPES = ("circle", "eight")
CONTROLLERS = (("PD", "pd"), ("RBFNN-O", "rbfnn-o"))
MARK = "<!-- tables -->"


def run_one(arm: str, shape: str, controller: str, settings: dict[str, float], progress) -> dict:
    """One run: its metrics, and the tool's trail over the first and the last period."""
    config = ExperimentConfig(robot=arm, controller=controller, trajectory=shape,
                              period=settings["period"], radius=settings["radius"],
                              duration=settings["duration"])  # fmt: skip
    exp = build(config)
    res = exp.run(progress=progress, on_divergence="return")
    doc = exp.metrics_doc(res)
    ref = exp.trajectory
    n = int(round(ref.period * config.rate))
    trail = {}
    for name, part in (("first", slice(0, n)), ("last", slice(len(res) - n, len(res)))):
        trail[name] = frame_positions(exp.robot, exp.robot.angles(res.q[part]), ref.frame)
    return {
        "arm": arm,
        "shape": shape,
        "controller": controller,
        "status": res.status,
        "frame": ref.frame,
        "center": list(ref.path.center),
        "mate": float(max(doc["MATE"])),
        "tool_mm": doc.get("tool_error_mm"),
        "reference_mm": doc.get("reference_path_error_mm"),
        "path": ref.path.position(np.arange(n) / config.rate),
        "trail": trail,
    }


def _task(arm: str, shape: str, controller: str, settings: dict[str, float]):
    return functools.partial(run_one, arm, shape, controller, settings)


#: The recorded case: one cycle of ``rbfnn run``'s reference of the arm, sampled at this rate
#: (Hz) with this white noise (rad), written as a CSV.
RECORDED_RATE, RECORDED_NOISE = 100.0, 1e-4
#: The waypoint case: the corners of a square of this side (m) in the base's horizontal plane,
#: centred where the tool is at the default start, at this speed (m/s), as tool points.
SQUARE_SIDE, SQUARE_SPEED = 0.1, 0.1


def _csv(path: Path, header: list[str], rows: np.ndarray) -> Path:
    lines = [",".join(header)] + [",".join(f"{x:.9g}" for x in r) for r in rows]
    write_text(path, "\n".join(lines) + "\n")
    return path


def write_recording(out: Path, arm: str, seed: int = 0) -> dict[str, Any]:
    """The CSV of one noisy cycle of ``arm``'s default reference, with how far the reference
    rbfnn makes of it is from the original over a period (rad), its period and its noise."""
    from rbfnn.experiment import build_robot, build_trajectory
    from rbfnn.trajectories.recorded import RecordedTrajectory

    config = ExperimentConfig(robot=arm)
    robot = build_robot(config)
    original = build_trajectory(config, robot)
    t = np.arange(0.0, original.period, 1.0 / RECORDED_RATE)
    q = original.evaluate(t)[0]
    q = q + np.random.default_rng(seed).normal(0.0, RECORDED_NOISE, q.shape)
    names = [robot.velocity_joint(i) for i in range(robot.nv)]
    path = _csv(out / f"{arm}_cycle.csv", ["t", *names], np.column_stack([t, q]))
    ref = RecordedTrajectory.from_file(path, robot)
    grid = np.linspace(0.0, original.period, 4096, endpoint=False)
    error = float(np.max(np.abs(ref.evaluate(grid)[0] - original.evaluate(grid)[0])))
    return {"arm": arm, "file": str(path), "error": error, "period": ref.period,
            "original_period": original.period, "sigma": float(np.median(ref.sigma))}  # fmt: skip


def write_square(out: Path, arm: str) -> Path:
    """The CSV of the waypoint case's tool points for ``arm``."""
    from rbfnn.experiment import build_robot
    from rbfnn.trajectories.toolpath import frame_positions, start_configuration

    robot = build_robot(ExperimentConfig(robot=arm))
    c = frame_positions(robot, start_configuration(robot)[None])[0]
    h = SQUARE_SIDE / 2
    corners = c + np.array([[h, h, 0], [-h, h, 0], [-h, -h, 0], [h, -h, 0]])
    return _csv(out / f"{arm}_square.csv", ["x", "y", "z"], corners)


def run_config(arm: str, controller: str, settings: dict[str, Any], duration: float,
               progress) -> dict:  # fmt: skip
    """One run of ``rbfnn run --robot ARM --controller CTRL`` with the reference ``settings``."""
    config = ExperimentConfig(robot=arm, controller=controller, duration=duration, **settings)
    exp = build(config)
    res = exp.run(progress=progress, on_divergence="return")
    doc = exp.metrics_doc(res)
    return {"arm": arm, "controller": controller, "status": res.status,
            "mate": float(max(doc["MATE"])), "tool_mm": doc.get("tool_error_mm"),
            "period": exp.trajectory.period}  # fmt: skip


def recorded_table(recordings: list[dict], runs: list[dict]) -> str:
    """The Markdown of the recorded case: RBFNN-O on each arm's reference and on its CSV."""
    lines = [
        f"\nOne cycle of each arm's `rbfnn run` reference, sampled at {RECORDED_RATE:g} Hz with "
        f"{RECORDED_NOISE:g} rad of white noise, written as a CSV (`OUT/ARM_cycle.csv`) and "
        "given back as `--trajectory FILE.csv`; RBFNN-O with defaults on both.\n",
        "| arm | period detected (s) | original's (s) | noise estimated (rad) | reference from "
        "the original (rad) | RBFNN-O on the original | on the CSV | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for rec in recordings:
        a, b = (r for r in runs if r["arm"] == rec["arm"])
        lines.append(
            f"| {rec['arm']} | {rec['period']:.6g} | {rec['original_period']:.6g} | "
            f"{rec['sigma']:.2g} | {rec['error']:.2e} | {a['mate']:.2e} | {b['mate']:.2e} | "
            f"{b['mate'] / a['mate']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def waypoint_table(runs: list[dict]) -> str:
    """The Markdown of the waypoint case: PD and RBFNN-O around each arm's square."""
    lines = [
        f"\nTool points: the corners of a {SQUARE_SIDE:g} m square (`OUT/ARM_square.csv`, "
        f"`--trajectory path --points FILE --speed {SQUARE_SPEED:g}`), a closed spline through "
        "them at that speed in m/s.\n",
        "| arm | period (s) | PD MATE | PD tool (mm) | RBFNN-O MATE | RBFNN-O tool (mm) "
        "| PD / RBFNN-O |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm in dict.fromkeys(r["arm"] for r in runs):
        pd, net = (next(r for r in runs if (r["arm"], r["controller"]) == (arm, c))
                   for c in ("pd", "rbfnn-o"))  # fmt: skip
        lines.append(
            f"| {arm} | {net['period']:.3g} | {pd['mate']:.2e} | {pd['tool_mm']:.3g} | "
            f"{net['mate']:.2e} | {net['tool_mm']:.3g} | {pd['mate'] / net['mate']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def table(runs: list[dict[str, Any]], settings: dict[str, float], wall: float) -> str:
    """The Markdown of the runs: one row per arm and shape, PD beside RBFNN-O."""
    lines = [
        f"Defaults of `rbfnn run`, 1000 Hz, {settings['duration']:g} s per run, a "
        f"{settings['radius']:g} m circle (radius) and eight (half-width) at a "
        f"{settings['period']:g} s period; MATE of the worst joint over the last period (rad), "
        f"the tool's largest distance from its path over that period (mm). All "
        f"{settings['runs']} runs of this page in {wall / 60:.0f} min on {settings['jobs']} "
        "worker(s).",
        "",
        "| arm | tool frame | path | reference from path (mm) | PD MATE | PD tool (mm) "
        "| RBFNN-O MATE | RBFNN-O tool (mm) | PD / RBFNN-O |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    by = {(r["arm"], r["shape"], r["controller"]): r for r in runs}
    for arm in dict.fromkeys(r["arm"] for r in runs):
        for shape in SHAPES:
            pd, net = by.get((arm, shape, "pd")), by.get((arm, shape, "rbfnn-o"))
            if pd is None or net is None:
                continue
            lines.append(
                f"| {arm} | {net['frame']} | {shape} | {net['reference_mm']:.1e} | "
                f"{pd['mate']:.2e} | {pd['tool_mm']:.3g} | {net['mate']:.2e} | "
                f"{net['tool_mm']:.3g} | {pd['mate'] / net['mate']:.0f} |"
            )
    return "\n".join(lines) + "\n"


def figure(runs: list[dict[str, Any]], path: Path) -> None:
    """The first arm's circle in its plane, with each controller's tool, first and last period."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arm = runs[0]["arm"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, (label, name) in zip(axes, CONTROLLERS, strict=True):
        r = next(
            x for x in runs if (x["arm"], x["shape"], x["controller"]) == (arm, "circle", name)
        )
        c = np.asarray(r["center"])
        ax.plot(*(r["path"][:, :2] - c[:2]).T * 1e3, "k--", lw=1, label="path")
        for part, style in (("first", "C1"), ("last", "C0")):
            ax.plot(*(r["trail"][part][:, :2] - c[:2]).T * 1e3, style, lw=1.2,
                    label=f"tool, {part} period")  # fmt: skip
        ax.set_title(f"{arm}, {label}: at most {r['tool_mm']:.3g} mm off, last period", fontsize=10)
        ax.set_xlabel("x - centre (mm)")
        ax.set_ylabel("y - centre (mm)")
        ax.set_aspect("equal")
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-references", help="output folder")
    p.add_argument("--duration", type=positive_float, default=300.0, help="simulated s per run")
    p.add_argument("--period", type=positive_float, default=4.0, help="the paths' period, s")
    p.add_argument("--radius", type=positive_float, default=0.1, help="radius, half-width, m")
    p.add_argument("--arms", type=name_list, default="ur5,panda", help="comma-separated arms")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: 2)")
    p.add_argument("--doc", default=None, help="a page whose table to rewrite")
    p.add_argument("--figure", default=None, help="where to write the figure (PNG)")
    args = p.parse_args(argv)
    jobs = args.jobs or min(2, default_jobs())
    settings = {"duration": args.duration, "period": args.period, "radius": args.radius,
                "jobs": jobs}  # fmt: skip
    out = Path(args.out)
    tasks = [_task(a, s, c, settings) for a in args.arms for s in SHAPES for _, c in CONTROLLERS]
    n_paths = len(tasks)
    t0 = time.perf_counter()
    try:
        recordings = [write_recording(out, arm) for arm in args.arms]
        for rec in recordings:
            for kind in ("auto", rec["file"]):
                reference = {"trajectory": kind}
                tasks.append(functools.partial(run_config, rec["arm"], "rbfnn-o", reference,
                                               args.duration))  # fmt: skip
        squares = {arm: write_square(out, arm) for arm in args.arms}
        tasks += [
            functools.partial(run_config, arm, c, {"trajectory": "path", "points": str(f),
                                                   "speed": SQUARE_SPEED}, args.duration)
            for arm, f in squares.items() for _, c in CONTROLLERS
        ]  # fmt: skip
        done = run_tasks(tasks, jobs, total=len(tasks) * args.duration, label="references")
    except RbfnnError as exc:
        print(f"references: error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    n_rec = 2 * len(recordings)
    runs, recorded, waypoints = (
        done[:n_paths],
        done[n_paths : n_paths + n_rec],
        done[n_paths + n_rec :],
    )
    settings["runs"] = len(done)
    text = (table(runs, settings, wall) + recorded_table(recordings, recorded)
            + waypoint_table(waypoints))  # fmt: skip
    summary = [{k: v for k, v in r.items() if k not in ("path", "trail")} for r in runs]
    record = {"settings": settings, "runs": summary, "recordings": recordings,
              "recorded": recorded, "waypoints": waypoints}  # fmt: skip
    write_json(out / "references.json", jsonable(record))
    write_text(out / "references.md", text)
    print(text)
    if args.figure:
        figure(runs, Path(args.figure))
    if args.doc:
        rewrite_tables(args.doc, text, MARK)
    return 0


if __name__ == "__main__":
    sys.exit(main())
