"""Every controller on a second engine: the MuJoCo plant beside Pinocchio's (docs/plants.md).

    python benchmarks/plants.py [--out rbfnn-plants] [--duration 300] [--jobs 2]
                                [--doc docs/plants.md]

Arms: UR5, Panda, Kinova (continuous joints, nq != nv) and the paper arm. Plants:

- Pinocchio: rbfnn's own plant, RK4 over ABA (the reference);
- MuJoCo, matched: MuJoCo's RK4 at the same step on an MJCF written from the URDF, the same
  rigid-body model (``rbfnn run --plant mujoco``);
- MuJoCo, MJCF as shipped: an MJCF that differs from the URDF the way the ones users bring do
  (:func:`shipped_mjcf`): rotor inertia and viscous damping on every joint, as MuJoCo
  Menagerie's Panda has them (``armature="0.1" damping="1"``), dry friction of 1 % of each
  joint's effort limit (MuJoCo's ``frictionloss``), and the URDF's joint limits as hard stops
  (``rbfnn run --mjcf OUT/mjcf/ARM.xml``). No controller's model knows any of it;
- MuJoCo, no dry friction: the same MJCF without its ``frictionloss``
  (``OUT/mjcf/ARM_no_friction.xml``), to tell what the dry friction costs.

Every run has ``rbfnn run``'s defaults (1 kHz, the arm's default reference, gains and rules)
for ``--duration`` seconds. Per run: the MATE of each joint over the last period and, on the
MJCF as shipped, how many ticks ended at a joint limit. ``--doc`` rewrites the tables of that
page (between its ``<!-- tables -->`` markers) from the results.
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
from rbfnn.engine.mjcf import mjcf_from_model
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.nodes import lattice_size
from rbfnn.parallel import default_jobs, run_tasks

ARMS = ("ur5", "panda", "kinova", "paper_2dof")
#: (column, ExperimentConfig settings, the shipped MJCF's dry friction): the MJCF's path is
#: added per arm.
PLANTS = (
    ("Pinocchio", {}, None),
    ("MuJoCo, matched", {"plant": "mujoco"}, None),
    ("MuJoCo, MJCF as shipped", {"plant": "mujoco"}, True),
    ("MuJoCo, no dry friction", {"plant": "mujoco"}, False),
)
#: (row, registry name)
CONTROLLERS = (
    ("PD", "pd"),
    ("PID", "pid"),
    ("MBFF", "mbff"),
    ("MBFF-avg", "mbff-avg"),
    ("CTC", "ctc"),
    ("Slotine-Li", "slotine-li"),
    ("ILC", "ilc"),
    ("RBFNN-L", "rbfnn-l"),
    ("RBFNN-O", "rbfnn-o"),
)
#: The shipped MJCF's additions: Menagerie's Panda joint defaults, and dry friction.
ARMATURE = 0.1  # kg m^2, every joint
DAMPING = 1.0  # N m s/rad, every joint
FRICTION_SHARE = 0.01  # of the joint's effort limit, N m
#: The largest lattice RBFNN-L is run with (nodes): the paper arm's 3^6 fits, 3^18 does not.
LATTICE_CAP = 2_000_000
MARK = "<!-- tables -->"


def shipped_mjcf(robot, friction: bool = True) -> str:
    """The arm's MJCF as shipped: the URDF's bodies, with :data:`ARMATURE` and :data:`DAMPING`
    on every joint, :data:`FRICTION_SHARE` of its effort limit as ``frictionloss`` (unless
    ``friction`` is False) and the URDF's limits as ranges (MuJoCo's soft joint-limit
    constraints)."""
    model = rbfnn.robots.with_armature(robot, np.full(robot.nv, ARMATURE)).model
    effort = np.where(np.isfinite(robot.effort_limit), robot.effort_limit, 0.0)
    return mjcf_from_model(
        model,
        name=f"{robot.name}_shipped",
        damping=np.full(robot.nv, DAMPING),
        frictionloss=FRICTION_SHARE * effort if friction else None,
        ranges=robot.angle_limits(),
        motors=True,
    )


def run_one(arm: str, plant: str, settings: dict, row: str, controller: str, duration: float,
            progress) -> dict:  # fmt: skip
    """One run (in a worker process) and its figures; a failure is recorded, not raised."""
    import warnings

    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    out = {"arm": arm, "plant": plant, "row": row, "controller": controller}
    try:
        cfg = ExperimentConfig(robot=arm, controller=controller, duration=duration, **settings)
        exp = build(cfg)
        t0 = time.perf_counter()
        res = exp.run(progress=progress, on_divergence="return")
        out.update(
            status=res.status,
            wall_s=time.perf_counter() - t0,
            MATE=exp.metrics(res)["MATE"] if len(res) else [],
            limits=res.meta.get("joint_limits"),
        )
    except Exception as exc:  # any failure: recorded with its message
        out.update(status="error", message=f"{type(exc).__name__}: {exc}", MATE=[])
    return out


def feasible(arm: str, controller: str) -> bool:
    if controller != "rbfnn-l":
        return True
    return lattice_size(3, 3 * rbfnn.robots.load(arm).nv) <= LATTICE_CAP


def fmt(x: float | None) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.2e}"


def worst(r: dict | None) -> float | None:
    if r is None or r.get("status") != "success" or not r.get("MATE"):
        return None
    return max(r["MATE"])


def limit_ticks(r: dict | None) -> str:
    lim = (r or {}).get("limits")
    if not lim:
        return "-"
    ticks = np.add(lim["ticks_lower"], lim["ticks_upper"])
    return f"{int(ticks.sum()):,}"


def tables(runs: list[dict], settings: dict) -> str:
    """The Markdown tables of the results."""
    by = {(r["arm"], r["plant"], r["row"]): r for r in runs}
    names = [p for p, _, _ in PLANTS]
    lines = [
        f"Defaults of `rbfnn run`, {settings['rate']:g} Hz, {settings['duration']:g} s per run "
        f"(MuJoCo {settings['mujoco']}); MATE of the worst joint over the last period (rad); "
        "on the MJCF as shipped, the ticks (summed over joints) that ended at a joint limit.",
        "",
    ]
    for arm in settings["arms"]:
        lines += [
            f"### {arm}",
            "",
            "| controller | " + " | ".join(names) + " | matched / Pinocchio | limit ticks |",
            "|---|" + "---|" * len(names) + "---|---|",
        ]
        for row, _ in CONTROLLERS:
            rs = [by.get((arm, p, row)) for p in names]
            if all(r is None for r in rs):
                continue
            mates = [worst(r) for r in rs]
            cells = [row] + [
                fmt(m) if m is not None else (r["status"] if r else "-")
                for m, r in zip(mates, rs, strict=True)
            ]
            ratio = mates[1] / mates[0] if mates[0] and mates[1] else None
            cells.append("-" if ratio is None else f"{ratio:.9f}")
            cells.append(limit_ticks(rs[2]))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += [
        "### RBFNN-O, PD and MBFF on the shipped MJCFs",
        "",
        "| arm | MJCF | RBFNN-O | PD | PD / RBFNN-O | MBFF | MBFF / RBFNN-O |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm in settings["arms"]:
        for plant in names[2:]:
            o, pd, mb = (worst(by.get((arm, plant, row))) for row in ("RBFNN-O", "PD", "MBFF"))
            if o is None:
                continue
            lines.append(
                f"| {arm} | {plant.removeprefix('MuJoCo, ')} | {fmt(o)} | {fmt(pd)} | "
                f"{'-' if pd is None else f'{pd / o:.0f}'} | {fmt(mb)} | "
                f"{'-' if mb is None else f'{mb / o:.2f}'} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-plants", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per run")
    p.add_argument("--arms", type=name_list, default=",".join(ARMS), help="comma-separated arms")
    p.add_argument("--rows", type=name_list, default=None, help="controller rows (default all)")
    add_page_options(p, from_json=True)
    args = p.parse_args(argv)
    out = Path(args.out)
    jobs = args.jobs or min(2, default_jobs())
    if args.from_json:
        import json

        doc = json.loads(Path(args.from_json).read_text())
        return report(tables(doc["runs"], doc["settings"]), args.doc, doc["runs"])
    rows = [c for c in CONTROLLERS if args.rows is None or c[0] in args.rows]
    mjcf = {}
    for arm in args.arms:
        robot = rbfnn.robots.load(arm)
        for friction, name in ((True, arm), (False, f"{arm}_no_friction")):
            path = out / "mjcf" / f"{name}.xml"
            write_text(path, shipped_mjcf(robot, friction))
            mjcf[arm, friction] = str(path)
    tasks = [
        functools.partial(
            run_one, arm, plant,
            {**extra, **({} if friction is None else {"mjcf": mjcf[arm, friction]})},
            row, ctrl, args.duration,
        )
        for arm in args.arms
        for row, ctrl in rows
        if feasible(arm, ctrl)
        for plant, extra, friction in PLANTS
    ]  # fmt: skip
    t0 = time.perf_counter()
    runs = run_tasks(tasks, jobs, total=len(tasks) * args.duration, label="plants")
    wall = time.perf_counter() - t0
    settings = {"arms": args.arms, "duration": args.duration, "rate": 1000.0, "jobs": jobs,
                "wall_s": wall, "rbfnn": rbfnn.__version__,
                "mujoco": _mujoco_version()}  # fmt: skip
    text = tables(runs, settings)
    write_text(out / "results.md", text)
    write_json(out / "results.json", jsonable({"settings": settings, "runs": runs}))
    print(f"{len(runs)} runs in {wall:.0f} s on {jobs} worker(s)")
    return report(text, args.doc, runs)


def _mujoco_version() -> str:
    from rbfnn.engine.mujoco_plant import require_mujoco

    return require_mujoco().__version__


def report(text: str, doc: str | None, runs: list[dict]) -> int:
    """Write the page's tables (``doc``), print them and what failed; exit code 1 if a run
    failed with an error (a run that diverged is a result)."""
    if doc:
        rewrite_tables(Path(doc), text, MARK)
    print(text)
    failed = [r for r in runs if r["status"] == "error"]
    for r in failed:
        print(f"{r['arm']} {r['plant']} {r['row']}: {r.get('message')}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
