"""RBFNN-O beside the classic ways of learning a periodic task: the tables of docs/baselines.md.

    python benchmarks/baselines.py [--out rbfnn-baselines] [--duration 300] [--jobs 2]
                                   [--doc docs/baselines.md]

Rows: PD, MBFF, Slotine-Li adaptive control (as it comes, and with its viscous friction
columns), iterative learning control, RBFNN-L where its lattice fits (3 levels per input: the
paper arm's 729 nodes; 3^18 on a 6-joint arm), RBFNN-O.
Arms: the paper arm, UR5, Panda and a generated 12-joint chain. Plants: as in the URDF; with a
1 kg payload at the tool that the URDF does not know; and with that payload and 0.5 N m s/rad of
viscous friction on every joint. Every run has ``rbfnn run``'s defaults (1 kHz, the arm's
default reference, gains and rules) for ``--duration`` seconds, and is the same run as
``rbfnn run --robot ARM --controller CTRL [--payload 1] [--friction 0.5]``.

Per run: the MATE of each joint over the last period; the worst joint's MATE period by period,
and the first period at which it is within twice its final value; and the controller's time per
call (p50, p99) on the run's last period. ``--doc`` rewrites the tables of that page (between
its ``<!-- tables -->`` markers) from the results.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

import numpy as np

import rbfnn
from rbfnn.bench.pages import add_page_options, rewrite_tables
from rbfnn.commands.args import name_list
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.metrics import mate_by_period, settled_period
from rbfnn.nodes import lattice_size
from rbfnn.parallel import default_jobs, run_tasks

ARMS = ("paper_2dof", "ur5", "panda", "chain12")
PLANTS = (
    ("URDF", {}),
    ("+1 kg", {"payload": 1.0}),
    ("+1 kg, friction", {"payload": 1.0, "viscous": 0.5}),
)
#: (row, registry name, parameters)
CONTROLLERS = (
    ("PD", "pd", {}),
    ("MBFF", "mbff", {}),
    ("Slotine-Li", "slotine-li", {}),
    ("Slotine-Li, viscous columns", "slotine-li", {"friction": "viscous"}),
    ("ILC", "ilc", {}),
    ("RBFNN-L", "rbfnn-l", {}),
    ("RBFNN-O", "rbfnn-o", {}),
)
#: The largest lattice RBFNN-L is run with (nodes): the paper arm's 3^6 fits, 3^18 does not.
LATTICE_CAP = 2_000_000
MARK = "<!-- tables -->"


def call_times(exp, res, calls: int = 2000) -> tuple[float, float]:
    """p50 and p99 of the controller's per-tick step, us, on the run's last ``calls`` ticks
    (their states, errors and reference; the learning goes on while timed)."""
    ctrl = exp.controller
    n = min(calls, len(res))
    sl = slice(len(res) - n, len(res))
    t = res.t[sl]
    qd, vd, ad = exp.trajectory.evaluate(t)
    feats = ctrl.features(t, qd, vd, ad)
    rows = [None] * n if feats is None else feats
    q, v, e = res.q[sl], res.v[sl], res.e[sl]
    de = vd - v
    clock = time.perf_counter_ns
    times = np.empty(n)
    step = ctrl.step
    for k in range(n):
        t0 = clock()
        step(e[k], de[k], q[k], v[k], rows[k])
        times[k] = clock() - t0
    return float(np.percentile(times, 50) / 1e3), float(np.percentile(times, 99) / 1e3)


def run_one(arm: str, plant: str, extra: dict, row: str, controller: str, params: dict,
            duration: float, progress) -> dict:  # fmt: skip
    """One run (in a worker process) and its figures; a failure is recorded, not raised, so
    that the other runs' results are kept."""
    try:
        out = _run_one(arm, plant, extra, controller, params, duration, progress)
    except Exception as exc:  # any failure: recorded with its message
        out = {"arm": arm, "plant": plant, "controller": controller, "status": "error",
                "message": f"{type(exc).__name__}: {exc}", "MATE": [], "periods_to_2x": None,
                "call_p50_us": float("nan"), "call_p99_us": float("nan")}  # fmt: skip
    out["row"] = row
    return out


def _run_one(arm, plant, extra, controller, params, duration, progress) -> dict:
    import warnings

    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    cfg = ExperimentConfig(
        robot=arm, controller=controller, duration=duration, params=dict(params), **extra
    )
    exp = build(cfg)
    t0 = time.perf_counter()
    res = exp.run(progress=progress, on_divergence="return")
    wall = time.perf_counter() - t0
    period = exp.trajectory.period
    by = mate_by_period(res.t, res.e, period)
    mates = [max(m) for m in by]
    final = exp.metrics(res)["MATE"] if len(res) else [float("nan")] * exp.robot.nv
    reach = settled_period(by, max(final))
    p50, p99 = call_times(exp, res) if res.status == "success" else (float("nan"),) * 2
    out = {
        "arm": arm,
        "plant": plant,
        "controller": controller,
        "status": res.status,
        "nv": exp.robot.nv,
        "wall_s": wall,
        "period_s": period,
        "MATE": final,
        "mate_by_period": mates,
        "periods_to_2x": reach,
        "call_p50_us": p50,
        "call_p99_us": p99,
    }
    c = exp.controller
    if hasattr(c, "body_masses"):  # Slotine-Li: where the last body's mass went
        out["last_mass"] = float(c.body_masses()[-1])
        out["last_mass_urdf"] = float(c.body_masses(c.theta0_)[-1])
        out["bounded_ticks"] = int(c.bounded_)
    return out


def feasible(arm: str, controller: str) -> bool:
    if controller != "rbfnn-l":
        return True
    return lattice_size(3, 3 * rbfnn.robots.load(arm).nv) <= LATTICE_CAP


def fmt(x: float | None) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.2e}"


def fmt_us(x: float | None) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.1f}"


def tables(runs: list[dict], settings: dict) -> str:
    """The Markdown tables of the results."""
    by = {(r["arm"], r["plant"], r["row"]): r for r in runs}
    lines = [
        f"Defaults of `rbfnn run`, {settings['rate']:g} Hz, {settings['duration']:g} s per run; "
        "MATE of the worst joint over the last period (rad), the first period within twice "
        "that, and the controller's time per call on the last 2000 ticks (p50 / p99, us).",
        "",
    ]
    for arm in settings["arms"]:
        lines += [
            f"### {arm}",
            "",
            "| controller | "
            + " | ".join(f"{p}: MATE | periods" for p, _ in PLANTS)
            + " | call p50 / p99 (us) |",
            "|---|" + "---|---|" * len(PLANTS) + "---|",
        ]
        for row, _, _ in CONTROLLERS:
            cells = [row]
            last = None
            for plant, _ in PLANTS:
                r = by.get((arm, plant, row))
                if r is None:
                    cells += ["(lattice too large)", "-"]
                    continue
                mate = max(r["MATE"]) if r["status"] == "success" and r["MATE"] else None
                cells += [fmt(mate) if mate is not None else r["status"],
                          str(r["periods_to_2x"] or "-")]  # fmt: skip
                if last is None or not np.isfinite(last.get("call_p50_us") or np.nan):
                    last = r
            if last is None:
                cells.append("-")
            else:
                cells.append(f"{fmt_us(last['call_p50_us'])} / {fmt_us(last['call_p99_us'])}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        "### Slotine-Li's estimate of the last body's mass (kg)",
        "",
        "| arm | URDF | URDF + 1 kg | estimate, +1 kg | estimate, +1 kg and friction (viscous "
        "columns) |",
        "|---|---|---|---|---|",
    ]
    for arm in settings["arms"]:
        a = by.get((arm, PLANTS[1][0], "Slotine-Li"))
        b = by.get((arm, PLANTS[2][0], "Slotine-Li, viscous columns"))
        if a and "last_mass" in a:
            m0 = a["last_mass_urdf"]
            lines.append(f"| {arm} | {m0:.3f} | {m0 + 1:.3f} | {_mass(a)} | {_mass(b)} |")
    return "\n".join(lines) + "\n"


def _mass(run: dict | None) -> str:
    """A run's estimate of the last body's mass, kg ("-" where there is none: a run that
    diverged has none, and its JSON holds null for the nan)."""
    m = None if run is None else run.get("last_mass")
    return "-" if m is None or not np.isfinite(m) else f"{m:.3f}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-baselines", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per run")
    p.add_argument("--arms", type=name_list, default=",".join(ARMS), help="comma-separated arms")
    add_page_options(p, from_json=True)
    args = p.parse_args(argv)
    out = Path(args.out)
    jobs = args.jobs or min(2, default_jobs())
    if args.from_json:
        import json

        doc = json.loads(Path(args.from_json).read_text())
        text = tables(doc["runs"], doc["settings"])
        s = doc["settings"]
        return report(text, args.doc, doc["runs"], s["wall_s"], s["duration"], s["jobs"])
    tasks = [
        functools.partial(run_one, arm, plant, extra, row, ctrl, params, args.duration)
        for arm in args.arms
        for row, ctrl, params in CONTROLLERS
        if feasible(arm, ctrl)
        for plant, extra in PLANTS
    ]
    t0 = time.perf_counter()
    runs = run_tasks(tasks, jobs, total=len(tasks) * args.duration, label="baselines")
    wall = time.perf_counter() - t0
    settings = {"arms": args.arms, "duration": args.duration, "rate": 1000.0, "jobs": jobs,
                "wall_s": wall, "rbfnn": rbfnn.__version__}  # fmt: skip
    text = tables(runs, settings)
    write_text(out / "results.md", text)
    write_json(out / "results.json", jsonable({"settings": settings, "runs": runs}))
    return report(text, args.doc, runs, wall, args.duration, jobs)


def report(text: str, doc: str | None, runs: list[dict], wall: float, duration: float,
           jobs: int) -> int:  # fmt: skip
    """Write the page's tables (``doc``), print them and what did not finish; exit code 1 if a
    run failed with an error (a run that diverged is a result)."""
    if doc:
        rewrite_tables(Path(doc), text, MARK)
    print(text)
    print(f"{len(runs)} runs of {duration:g} s on {jobs} worker(s) in {wall:.0f} s.")
    for r in runs:  # every run that did not finish, with its message
        if r["status"] != "success":
            where = f"{r['arm']} / {r['plant']} / {r['row']}"
            print(f"{where}: {r['status']} {r.get('message', '')}", file=sys.stderr)
    return int(any(r["status"] == "error" for r in runs))


if __name__ == "__main__":
    sys.exit(main())
