"""``rbfnn robots``: the arms ``rbfnn.robots.load`` knows, with their DOF and source file."""

from __future__ import annotations

import argparse
import json
import warnings

__all__ = ["register", "run", "robot_table"]


def register(sub: argparse._SubParsersAction) -> None:
    pp = sub.add_parser(
        "robots",
        help="list the registered arms (example-robot-data and bundled) with DOF and file",
        description="Every fixed-base arm rbfnn registers: the paper's bundled 2-DOF arm and "
        "the arms of the installed example-robot-data (single arms of multi-arm robots, with "
        "the other joints locked). Each is loaded to report nq, nv and the joints locked. Any "
        "other URDF loads by path, and 'chain<N>' is a generated N-joint arm.",
    )
    pp.add_argument("--json", action="store_true", help="print the table as JSON")
    pp.set_defaults(func=run)


def robot_table() -> list[dict]:
    """One row per registered arm: name, nq, nv, locked joints, file, description."""
    from rbfnn.robots import PAPER_URDF, ROBOTS, load, robot_data_dir

    root = robot_data_dir()
    rows = []
    with warnings.catch_warnings():  # missing meshes, non-physical welded links: not news here
        warnings.simplefilter("ignore")
        paper = load("paper_2dof")
        rows.append(_row("paper_2dof", paper, str(PAPER_URDF), "the paper's 2-DOF arm (bundled)"))
        for name, e in ROBOTS.items():
            r = load(name)
            rows.append(_row(name, r, str(root / e.file), e.description, rel=e.file))
    return rows


def _row(name, robot, path, description, rel=None) -> dict:
    return {
        "name": name,
        "nq": robot.nq,
        "nv": robot.nv,
        "locked": len(robot.locked),
        "file": rel or path,
        "path": path,
        "description": description,
    }


def run(args: argparse.Namespace) -> int:
    from rbfnn.robots import robot_data_dir

    rows = robot_table()
    if args.json:
        print(json.dumps({"robot_data_dir": str(robot_data_dir()), "robots": rows}, indent=2))
        return 0
    w = max(len(r["name"]) for r in rows)
    print(f"{'name':<{w}}  {'DOF':>3}  {'nq':>3}  {'locked':>6}  file")
    for r in rows:
        print(f"{r['name']:<{w}}  {r['nv']:>3}  {r['nq']:>3}  {r['locked']:>6}  {r['file']}")
    print()
    print(f"example-robot-data files are under {robot_data_dir()}")
    print("Also: any URDF path, and chain<N> (a generated N-joint arm, chain<N>:<seed>).")
    return 0
