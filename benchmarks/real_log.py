"""Identification from a real arm's log: fitted on its first 70 % in time, judged on the rest.

    python benchmarks/real_log.py                      # the Franka Panda log in benchmarks/data
    python benchmarks/real_log.py --doc docs/identification.md

The log (``benchmarks/data/panda_gaz2019_excitation``: a real Panda's excitation with its
measured joint torques, 21 s at about 1 kHz with uneven sample times; its README gives the
source and the licence) is read as ``rbfnn identify --log`` reads a CSV
(:func:`rbfnn.identification.from_csv`: resampled to an even grid, zero-phase filtered,
velocities and accelerations by differences). The fit sees the first 70 % of the samples in
time; the torques of the last 30 % are predicted by

- the URDF alone (``pin.rnea`` of example-robot-data's Panda);
- the URDF with each joint's armature, viscous and Coulomb friction fitted;
- the URDF's links fitted too (the identifiable base set, pulled toward the URDF's values),

and the RMS of the measured torque minus each prediction is printed per joint, with the check
that every estimate is physical (non-negative armature and friction, consistent inertias).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import rbfnn
from rbfnn.identification import fit, from_csv

HERE = Path(__file__).resolve().parent
LOG = HERE / "data" / "panda_gaz2019_excitation" / "log.csv"


def predicted(robot: rbfnn.Robot, ident, data) -> np.ndarray:
    """The torque ``robot`` (with ``ident``'s estimates, if any) needs at the data's samples,
    (K, nv) N m: RNEA with its armature, plus the fitted friction."""
    if ident is not None:
        return ident.torque(robot, data.q, data.v, data.a)
    d = robot.model.createData()
    return np.array([pin.rnea(robot.model, d, *x) for x in zip(data.q, data.v, data.a,
                                                              strict=True)])  # fmt: skip


def physical(robot: rbfnn.Robot, ident) -> bool:
    """Non-negative armature and friction, and every body's pseudo-inertia positive
    semidefinite (to the rounding of its trace: a fit may leave a body on the boundary)."""
    ok = bool((ident.armature >= 0).all() and (ident.viscous >= 0).all())
    ok &= bool((ident.coulomb >= 0).all())
    model = ident.apply(robot).model
    for inertia in list(model.inertias)[1:]:
        J = pin.PseudoInertia.FromInertia(inertia).toMatrix()
        ok &= bool(np.linalg.eigvalsh(J)[0] >= -1e-9 * np.trace(J))
    return ok


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--log", default=str(LOG), help="a CSV log (t, joints, tau_<joint>)")
    p.add_argument("--robot", default="panda", help="the arm whose URDF the log is of")
    p.add_argument("--train", type=float, default=0.7, help="share of the log fitted on")
    p.add_argument("--json", default=None, help="write the figures as JSON")
    args = p.parse_args(argv)
    if not Path(args.log).is_file():
        print(f"real_log.py: no log at {args.log}", file=sys.stderr)
        return 2
    robot = rbfnn.robots.load(args.robot)
    data = from_csv(args.log, robot)
    train, test = data.split(args.train)
    rows = {"URDF alone": predicted(robot, None, test)}
    fits = {}
    for label, links in (("armature and friction fitted", False), ("links fitted too", True)):
        fits[label] = fit(robot, train, links=links, warn=False)
        rows[label] = predicted(robot, fits[label], test)
    names = robot.velocity_joint_names
    print(
        f"{args.log}: {len(data):,} samples over {data.duration:.1f} s; fitted on the first "
        f"{args.train:.0%} ({train.duration:.1f} s), predicting the last {test.duration:.1f} s."
    )
    print("| prediction | RMS, all joints (N m) | " + " | ".join(names) + " | physical |")
    print("|---|---|" + "---|" * len(names) + "---|")
    doc = {}
    for label, tau in rows.items():
        r = test.tau - tau
        per = np.sqrt(np.mean(r**2, axis=0))
        total = float(np.sqrt(np.mean(r**2)))
        phys = "-" if label not in fits else ("yes" if physical(robot, fits[label]) else "NO")
        print(f"| {label} | {total:.3f} | " + " | ".join(f"{x:.3f}" for x in per) + f" | {phys} |")
        doc[label] = {"rms": total, "rms_per_joint": per.tolist(), "physical": phys}
    base = doc["URDF alone"]["rms"]
    for label in fits:
        print(f"{label}: {base / doc[label]['rms']:.2f} times better than the URDF alone.")
    links = fits["links fitted too"]
    print("Estimates with the links fitted (armature kg m^2, viscous N m s/rad, Coulomb N m):")
    for line in links.table():
        print("  " + line)
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
