"""What the URDF lacks, identified, and what it is worth: the tables of docs/identification.md.

    python benchmarks/identification.py [--arms ur5,panda,kinova,so101,paper_2dof]
                                        [--duration 300] [--json FILE] [--doc PAGE]

1. **Identified against the truth.** ``rbfnn identify`` (:func:`rbfnn.experiment.identify`:
   60 s of its optimized excitation under PD, then the fit, links held at the URDF's) with
   ``--armature 0.02 --friction 0.5 --coulomb 1`` in the plant, under the ideal loop and both
   profiles (the hobby profile declares its servos' 0.012 kg m^2 in the arm, so the plant's
   whole rotor is 0.032 there). Per arm and loop: the largest error of the armature, the
   viscous and the Coulomb friction over the joints, in percent of the truth and in the
   estimate's own standard deviations.
2. **What it is worth.** RBFNN-O and PD for ``--duration`` s under ``--profile industrial``
   (its 0.02 kg m^2 rotor unknown; ``--profile hobby --model-armature 0 --armature 0.012`` on
   SO-101): with nothing declared (the learning guard alone), with the true values declared
   (an identification file holding the plant's truth, ``--model``), and with ``--identify``.
   Worst joint's MATE over the last period, rad.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from tqdm import tqdm

from rbfnn.bench.pages import add_page_options, rewrite_tables
from rbfnn.experiment import ExperimentConfig, build, identify
from rbfnn.identification import Identification

#: The markers of the tables this script writes on its page.
MARK = "<!-- identified -->"
ARMS = ("ur5", "panda", "kinova", "so101", "paper_2dof")
#: The plant of part 1: (armature, viscous, coulomb) on every joint.
TRUTH = (0.02, 0.5, 1.0)
LOOPS = ("ideal", "industrial", "hobby")


def _loop(arm: str, loop: str) -> dict:
    return {} if loop == "ideal" else {"profile": loop}


def identified_row(arm: str, loop: str) -> dict:
    """Part 1 on one arm and loop."""
    armature, viscous, coulomb = TRUTH
    config = ExperimentConfig(robot=arm, armature=armature, viscous=viscous, coulomb=coulomb,
                              **_loop(arm, loop))  # fmt: skip
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        found = identify(config)
    ident = found.identification
    declared = np.asarray(build(config).robot.model.armature, dtype=float)
    truth = {"armature": declared + armature, "viscous": viscous, "coulomb": coulomb}
    row = {"arm": arm, "loop": loop, "wall_s": time.perf_counter() - t0}
    for name, true in truth.items():
        est, std = ident.value(name), ident.std(name)
        err = est - true
        row[f"{name}_pct"] = float(np.max(np.abs(err) / np.abs(true)) * 100)
        row[f"{name}_sigmas"] = float(np.max(np.abs(err) / std))
    row["condition"] = float(ident.condition)
    return row


def truth_file(arm: str, config: ExperimentConfig, folder: Path) -> str:
    """An identification file that holds the plant's own rotor and friction."""
    robot = build(config).robot
    nv = robot.nv
    a = np.asarray(config.armature if config.armature is not None else 0.02, dtype=float)
    declared = np.asarray(robot.model.armature, dtype=float)
    zero = np.zeros(nv)
    ident = Identification(
        arm=robot.name, joints=robot.velocity_joint_names,
        armature=declared + np.broadcast_to(a, (nv,)), viscous=zero.copy(), coulomb=zero.copy(),
        armature_std=zero.copy(), viscous_std=zero.copy(), coulomb_std=zero.copy(),
        excited={p: np.ones(nv, dtype=bool) for p in ("armature", "viscous", "coulomb")},
        residual=zero.copy(), condition=1.0, source={"kind": "truth", "arm": arm},
    )  # fmt: skip
    return str(ident.save(folder / f"{arm}-truth.json"))


def worth_rows(arm: str, duration: float, folder: Path) -> list[dict]:
    """Part 2 on one arm: PD and RBFNN-O, nothing declared, the truth, --identify."""
    loop = ({"profile": "hobby", "model_armature": 0.0, "armature": 0.012} if arm == "so101"
            else {"profile": "industrial"})  # fmt: skip
    base = ExperimentConfig(robot=arm, duration=duration, **loop)
    if base.armature is None:
        base = base.replace(armature=0.02)  # the profile's own, named for the truth file
    truth = truth_file(arm, base, folder)
    rows = []
    for label, changes in (("nothing declared", {}), ("true values declared", {"model": truth}),
                           ("--identify", {"identify": True})):  # fmt: skip
        row = {"arm": arm, "loop": "hobby, rotor unknown" if arm == "so101" else "industrial",
               "case": label}  # fmt: skip
        for ctrl in ("pd", "rbfnn-o"):
            exp = build(base.replace(controller=ctrl, **changes))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = exp.run(on_divergence="return")
            doc = exp.metrics_doc(res)
            row[ctrl] = float(max(doc["MATE"])) if res.ok else float("nan")
            row[f"{ctrl}_trend"] = doc["trend"]["state"]
            row[f"{ctrl}_guard"] = len((res.meta.get("guard") or {}).get("events", []))
        row["ratio"] = row["pd"] / row["rbfnn-o"]
        rows.append(row)
    return rows


def tables(doc: dict) -> str:
    out = ["Identified against the truth: `--armature 0.02 --friction 0.5 --coulomb 1` in the "
           "plant, 60 s of excitation, links held at the URDF's. Largest error over the joints, "
           "in % of the truth and in the estimate's standard deviations.", "",
           "| arm | loop | armature % | armature sigmas | viscous % | viscous sigmas | "
           "Coulomb % | Coulomb sigmas | condition |",
           "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in doc["identified"]:
        out.append(
            f"| {r['arm']} | {r['loop']} | {r['armature_pct']:.2f} | {r['armature_sigmas']:.2f} | "
            f"{r['viscous_pct']:.2f} | {r['viscous_sigmas']:.2f} | {r['coulomb_pct']:.2f} | "
            f"{r['coulomb_sigmas']:.2f} | {r['condition']:.3g} |"
        )
    out += ["", f"What it is worth: {doc['duration']:g} s, worst joint's MATE over the last "
            "period (rad); guard: the learning guard's actions in the RBFNN-O run.", "",
            "| arm | loop | case | PD | RBFNN-O | PD / RBFNN-O | RBFNN-O trend | guard |",
            "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in doc["worth"]:
        out.append(
            f"| {r['arm']} | {r['loop']} | {r['case']} | {r['pd']:.3g} | {r['rbfnn-o']:.3g} | "
            f"{r['ratio']:.3g} | {r['rbfnn-o_trend']} | {r['rbfnn-o_guard']} |"
        )
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arms", default=",".join(ARMS), help="comma-separated arms")
    p.add_argument("--loops", default=",".join(LOOPS), help="loops of part 1")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s of part 2's runs")
    p.add_argument("--json", default=None, help="write the figures as JSON")
    add_page_options(p)  # --doc (its --jobs is not used: the runs go one by one)
    args = p.parse_args(argv)
    arms = args.arms.split(",")
    loops = args.loops.split(",")
    doc = {"duration": args.duration, "identified": [], "worth": []}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for arm, loop in tqdm([(a, lp) for a in arms for lp in loops], desc="identify"):
            doc["identified"].append(identified_row(arm, loop))
        for arm in tqdm(arms, desc="runs"):
            doc["worth"] += worth_rows(arm, args.duration, Path(tmp))
    doc["wall_s"] = time.perf_counter() - t0
    text = tables(doc)
    print(text)
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
    if args.doc:
        rewrite_tables(Path(args.doc), text, MARK)
    return 0


if __name__ == "__main__":
    sys.exit(main())
