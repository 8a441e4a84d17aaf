"""RBFNN-O and PD with ``--identify`` on every arm: the targets of docs/identification.md.

    python benchmarks/identify_targets.py [--arms ...] [--duration 300] [--json FILE]
                                          [--doc docs/identification.md]

Two groups, each arm with ``rbfnn run``'s defaults for ``--duration`` s and ``--identify``
(60 s of the optimized excitation under PD on the same plant and loop first, then the fit,
links held at the URDF's; its result given to the controller and its default gains):

- **industrial**: ``--profile industrial`` with its 0.02 kg m^2 rotor unknown, on every arm
  ``rbfnn robots`` lists but the 2- and 3-joint demonstrators and the hobby arms, and on the
  industrial and mixed-axis URDFs of ``benchmarks/urdf``. Target: RBFNN-O at most 1e-3 rad
  and at most PD / 20, with no upward drift;
- **hobby**: ``--profile hobby --model-armature 0 --armature 0.012`` (the servos' rotor in
  the plant alone) on SO-101, SO-100 and the desktop servo arm. Target: at most PD / 10 and
  at most 1.5e-3 rad.

The identification is made once per arm and given to both controllers
(:func:`rbfnn.experiment.identify`, then ``build(config, identified=...)``). Per arm: the
worst joint's MATE over the last period of each, their ratio, RBFNN-O's trend, and the
guard's actions. Resumable: the runs already in ``--json`` are kept.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

from tqdm import tqdm

import rbfnn
from rbfnn.bench.pages import add_page_options, rewrite_tables
from rbfnn.experiment import ExperimentConfig, build, identify
from rbfnn.io import write_json

#: The markers of the tables this script writes on its page.
MARK = "<!-- identify targets -->"
HERE = Path(__file__).resolve().parent
#: The 2- and 3-joint demonstrators and the hobby arms, which the industrial group leaves out.
LEFT_OUT = ("paper_2dof", "double_pendulum", "double_pendulum_continuous",
            "double_pendulum_simple", "asr_twodof", "finger_edu", "so100", "so101")  # fmt: skip
URDFS = {"heavy_industrial": HERE / "urdf" / "heavy_industrial.urdf",
         "mixed_axes": HERE / "urdf" / "mixed_axes.urdf",
         "desktop_servo": HERE / "urdf" / "desktop_servo.urdf"}  # fmt: skip
GROUPS = {
    "industrial": ({"profile": "industrial"}, 1e-3, 20.0),
    "hobby": ({"profile": "hobby", "model_armature": 0.0, "armature": 0.012}, 1.5e-3, 10.0),
}
HOBBY_ARMS = ("so101", "so100", "desktop_servo")


def default_arms() -> list[tuple[str, str]]:
    """(group, arm) of both groups."""
    industrial = [a for a in rbfnn.robots.available() if a not in LEFT_OUT and "<" not in a]
    industrial += ["heavy_industrial", "mixed_axes"]
    return [("industrial", a) for a in industrial] + [("hobby", a) for a in HOBBY_ARMS]


def run_arm(group: str, arm: str, duration: float) -> dict:
    """Both controllers on one arm, after one identification."""
    loop, _, _ = GROUPS[group]
    robot = str(URDFS.get(arm, arm))
    config = ExperimentConfig(robot=robot, duration=duration, identify=True, **loop)
    t0 = time.perf_counter()
    row: dict = {"group": group, "arm": arm}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = identify(config)
        row["identify_s"] = time.perf_counter() - t0
        row["armature"] = found.identification.armature.tolist()
        for ctrl in ("pd", "rbfnn-o"):
            exp = build(config.replace(controller=ctrl), identified=found.identification)
            res = exp.run(on_divergence="return")
            doc = exp.metrics_doc(res)
            row[ctrl] = float(max(doc["MATE"])) if res.ok else float("inf")
            row[f"{ctrl}_status"] = res.status
            row[f"{ctrl}_trend"] = doc["trend"]["state"]
            row[f"{ctrl}_guard"] = len((res.meta.get("guard") or {}).get("events", []))
    row["ratio"] = row["pd"] / row["rbfnn-o"]
    row["wall_s"] = time.perf_counter() - t0
    return row


def meets(row: dict) -> bool:
    _, top, ratio = GROUPS[row["group"]]
    return bool(
        row["rbfnn-o"] <= top and row["ratio"] >= ratio and row["rbfnn-o_trend"] != "drifting"
    )


def tables(rows: list[dict], duration: float) -> str:
    out = [
        f"`--identify`, then {duration:g} s of `rbfnn run`'s defaults; worst joint's MATE over "
        "the last period (rad). industrial: `--profile industrial` (its rotor unknown), "
        "target RBFNN-O <= 1e-3 rad and PD / RBFNN-O >= 20, no drift; hobby: `--profile hobby "
        "--model-armature 0 --armature 0.012`, target <= 1.5e-3 rad and >= 10.",
        "",
        "| group | arm | PD | RBFNN-O | PD / RBFNN-O | RBFNN-O trend | guard | target |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['group']} | {r['arm']} | {r['pd']:.3g} | {r['rbfnn-o']:.3g} | "
            f"{r['ratio']:.3g} | {r['rbfnn-o_trend']} | {r['rbfnn-o_guard']} | "
            f"{'yes' if meets(r) else 'NO'} |"
        )
    ok = sum(meets(r) for r in rows)
    wall = sum(r["wall_s"] for r in rows) / 60
    out += ["", f"{ok} of {len(rows)} arms meet their target; {wall:.0f} min of wall time."]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arms", default=None, help="GROUP:ARM,... (default: both groups' arms)")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per run")
    p.add_argument("--json", default="rbfnn-identify-targets.json", help="results (resumable)")
    add_page_options(p)  # --doc (its --jobs is not used: the runs go one by one)
    args = p.parse_args(argv)
    todo = default_arms() if args.arms is None else [
        tuple(x.split(":", 1)) for x in args.arms.split(",")]  # fmt: skip
    path = Path(args.json)
    rows = json.loads(path.read_text()) if path.is_file() else []
    have = {(r["group"], r["arm"]) for r in rows}
    for group, arm in tqdm([t for t in todo if tuple(t) not in have], desc="arms"):
        rows.append(run_arm(group, arm, args.duration))
        write_json(path, rows)
    order = {tuple(t): i for i, t in enumerate(todo)}
    rows = sorted((r for r in rows if (r["group"], r["arm"]) in order),
                  key=lambda r: order[(r["group"], r["arm"])])  # fmt: skip
    text = tables(rows, args.duration)
    print(text)
    if args.doc:
        rewrite_tables(Path(args.doc), text, MARK)
    return 0


if __name__ == "__main__":
    sys.exit(main())
