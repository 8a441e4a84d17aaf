"""How close each registered arm's default reference comes to its floor and to itself.

    python benchmarks/clearance.py [--arms ur5,so101] [--json out.json] [--doc docs/clearance.md]

For every arm ``rbfnn robots`` lists (and ``chain6``), the default reference of ``rbfnn run``
(the checked default), and its default ``--trajectory circle`` and ``eight`` where they
build, are checked by :func:`rbfnn.trajectories.clearance.check_clearance` with the default
clearances (2 cm to
the floor, 5 mm between checked pairs) and the arm's default floor. Timed, in one process, one
arm after the other (the default reference's check only):

- ``build``: the check geometry and the allowed-collision matrix (:mod:`rbfnn.robots.collision`,
  :mod:`rbfnn.robots.acm`), built with an empty cache;
- ``check``: the check of one period, with the cache warm (the median of three);
- the checked default (:func:`rbfnn.trajectories.checked_reference`): its seed, the references
  it checked and the time of its whole search, with the geometry's cache warm and the search
  not read from its own (``cache=False``);
- ``on the meshes`` (not timed): the default reference and the tool paths at samples twice as
  fine as the check's, on the URDF's own collision meshes: the least height above the floor
  of a mesh the floor check watches, and the least distance of a checked pair of meshes,
  computed where the two links' simplified shapes (which contain the meshes) are within 3 cm.
  Links with no collision mesh of their own (those given a stand-in) have none to measure.

The folder ``$RBFNN_CACHE_DIR`` is set to a fresh temporary one for the run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import rbfnn
from rbfnn.errors import RbfnnError
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import write_json, write_text
from rbfnn.robots.collision_cache import clearance_model
from rbfnn.trajectories import checked_reference
from rbfnn.trajectories.clearance import check_clearance


def arms() -> list[str]:
    return [n for n in rbfnn.robots.available() if not n.startswith("chain<")] + ["chain6"]


def tool_paths(arm: str) -> list[dict]:
    """The default ``--trajectory circle`` and ``eight`` of ``arm``, where they build."""
    from rbfnn.errors import RbfnnError

    out = []
    for shape in ("circle", "eight"):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                exp = build(ExperimentConfig(robot=arm, controller="pd", duration=0.01,
                                             trajectory=shape))  # fmt: skip
                c = check_clearance(exp.robot, exp.trajectory)
                geom, acm = clearance_model(exp.robot)
                meshes = on_meshes(exp.robot, exp.trajectory, c.samples, geom, acm,
                                   c.floor_height)  # fmt: skip
        except RbfnnError as exc:
            out.append({"arm": arm, "path": shape, "error": str(exc).split(";")[0][:90]})
            continue
        out.append({"arm": arm, "path": shape, **c.to_dict(), "meshes": meshes})
    return out


def _mesh_cells(m: dict | None) -> str:
    """The two mesh columns of a row."""
    if m is None:
        return "| |"
    fl = "none" if m["floor"] is None else f"{m['floor']:.3f}"
    sd = "-" if m["self"] is None else f"{m['self']:.4f}"
    return f"{fl} | {sd} |"


def _mesh_keeps(m: dict | None, clearance) -> bool:
    """Whether the meshes keep both clearances."""
    return m is not None and (m["floor"] is None or m["floor"] >= clearance[0]) and (
        m["self"] is None or m["self"] >= clearance[1])  # fmt: skip


def measure(arm: str) -> dict:
    from rbfnn.experiment import build_robot

    config = ExperimentConfig(robot=arm, controller="pd", duration=0.01)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = build_robot(config)
        t0 = time.perf_counter()  # before the run's own build reads it from the cache
        geom, acm = clearance_model(robot)
        built = time.perf_counter() - t0
    exp = build(config, robot=robot)
    traj = exp.trajectory
    times, c = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        c = check_clearance(robot, traj)
        times.append(time.perf_counter() - t0)
    stand_ins = [str(w.message) for w in caught if "stand-in" in str(w.message)]
    meshes = on_meshes(robot, traj, c.samples, geom, acm, c.floor_height)
    return {
        "meshes": meshes,
        "checked": checked(robot, traj),
        "seed": exp.seed,
        "raw_ok": raw_passes(robot, traj),
        "arm": arm,
        "objects": len(geom),
        "pairs_left_out": {r: acm.count(r) for r in ("adjacent", "default", "always", "never")},
        "build_s": built,
        "check_s": statistics.median(times),
        "no_floor": robot.no_floor,
        "stand_ins": geom.stand_ins,
        "warnings": stand_ins,
        **c.to_dict(),
        "tool_paths": tool_paths(arm),
    }


#: Pairs of meshes are measured where their links' simplified shapes are closer than this, m.
NEAR = 0.03


def on_meshes(robot, traj, samples: int, geom, acm, floor_z: float | None) -> dict:
    """The reference against the URDF's own collision meshes at ``2 samples`` even times over
    its period (module notes): ``{"floor": least height above the floor or None, "self":
    least pair distance or None, "samples": ...}``, m."""
    import coal
    import pinocchio as pin

    from rbfnn.robots.acm import PairDistances, candidate_pairs
    from rbfnn.trajectories.clearance import lowest_point

    raw = robot.geometry("collision")
    objs = raw.geometryObjects
    names = [robot.model.frames[o.parentFrame].name for o in objs]

    class Raw:
        model, links = raw, names

    pairs = [(i, j) for i, j in candidate_pairs(Raw) if not acm.allows(names[i], names[j])]
    simple = [(i, j) for i, j in candidate_pairs(geom)
              if not acm.allows(geom.links[i], geom.links[j])]  # fmt: skip
    near = PairDistances(robot, geom, simple) if simple else None
    parents = robot.model.parents
    watched = [k for k, o in enumerate(objs)
               if o.parentJoint != 0 and parents[o.parentJoint] != 0]  # fmt: skip
    span = traj.period if traj.repeats else traj.window
    t = np.linspace(0.0, span, 2 * samples, endpoint=False)
    q = traj.evaluate(t)[0]
    data, gdata = robot.model.createData(), pin.GeometryData(raw)
    req = coal.DistanceRequest()
    low, least = np.inf, np.inf
    for x in robot.configuration(q):
        pin.forwardKinematics(robot.model, data, x)
        pin.updateGeometryPlacements(robot.model, data, raw, gdata)
        if floor_z is not None and watched:
            low = min(low, min(lowest_point(objs[k].geometry, gdata.oMg[k]) for k in watched))
        if near is None or not pairs:
            continue
        near.update(x)
        d = near.bounded(NEAR)
        close = {frozenset((geom.links[i], geom.links[j]))
                 for (i, j), dk in zip(simple, d, strict=True) if dk < NEAR}  # fmt: skip
        for i, j in pairs:
            if frozenset((names[i], names[j])) in close:
                Ti, Tj = gdata.oMg[i], gdata.oMg[j]
                least = min(least, coal.distance(
                    objs[i].geometry, coal.Transform3s(Ti.rotation, Ti.translation),
                    objs[j].geometry, coal.Transform3s(Tj.rotation, Tj.translation), req,
                    coal.DistanceResult()))  # fmt: skip
    return {"floor": None if floor_z is None or not watched else float(low - floor_z),
            "self": None if not np.isfinite(least) else float(least),
            "samples": len(t)}  # fmt: skip


def raw_passes(robot, traj) -> bool | None:
    """Whether the generator's own reference of seed 0 keeps the clearances (None: the arm's
    default is not the Fourier generator's)."""
    from rbfnn.trajectories import FourierTrajectory

    if not isinstance(traj, FourierTrajectory):
        return None
    return check_clearance(robot, FourierTrajectory.random(robot), stop=True).ok


def checked(robot, traj) -> dict:
    """The checked default (:func:`rbfnn.trajectories.checked_reference`) of an arm whose
    default reference is the generator's Fourier series; its seed, tries, distances and
    time, or the one line where none passes."""
    from rbfnn.trajectories import FourierTrajectory

    if not isinstance(traj, FourierTrajectory):
        return {"skipped": "its default reference is not the Fourier generator's"}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ck = checked_reference(robot, cache=False)  # the search itself, not its kept result
    except RbfnnError as exc:
        return {"error": str(exc), "seconds": time.perf_counter() - t0}
    seconds = time.perf_counter() - t0
    raw = FourierTrajectory.random(robot)
    same = bool(np.array_equal(ck.trajectory.offset, raw.offset)
                and np.array_equal(ck.trajectory.sin_coeffs, raw.sin_coeffs))  # fmt: skip
    return {
        **ck.clearance.to_dict(),
        "seed": ck.seed,
        "tried": ck.tried,
        "seconds": seconds,
        "same_as_default": same,
    }


def render(rows: list[dict], meta: dict) -> str:
    lines = [
        "# Clearance of the default references",
        "",
        "How close the default reference of `rbfnn run` (with no `--seed`: the checked default",
        "below) brings each registered arm to its floor and to itself, by the check of",
        "`rbfnn.trajectories.clearance` (outer",
        "polytopes of the URDF's collision meshes, the generated allowed-collision matrix,",
        "sampling by conservative advancement: a reference whose sampled distances clear the",
        "clearance plus 1 mm clears it at every instant). Written by `benchmarks/clearance.py`;",
        "do not edit the table by hand.",
        "",
        f"Made by `{meta['command']}` on {meta['date']}, {meta['machine']}, at commit "
        f"{meta['commit']}.",
        "",
        "Clearances: 2 cm to the floor (by default the plane the base's own geometry stands on;",
        "the base's geometry and the first moving links are left out of it), 5 mm between checked",
        "pairs. build: the geometry and the matrix with an empty cache; check: one period with the",
        "cache warm (median of 3). On the meshes: the same reference at samples twice as fine",
        "on the URDF's own collision meshes, the least height of a watched mesh above the floor",
        "and the least distance of a checked pair of meshes (computed where the links'",
        "simplified shapes are within 3 cm; '-': none came that close). Links given a",
        "stand-in have no mesh of their own to measure.",
        "",
        "| arm | seed | floor z (m) | least height (m) | link, t (s) | least pair distance (m) "
        "| pair, t (s) | passes | build (s) | check (s) | samples | height on the meshes (m) "
        "| pair on the meshes (m) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["floor_height"] is None:
            fz, fl, fw = "none", "-", r["no_floor"] or "-"
        else:
            fz = f"{r['floor_height']:.3f}"
            fl = "-" if r["floor"] is None else f"{r['floor']:.3f}"
            fw = f"{r['floor_link']}, {r['floor_time']:.2f}"
        if r["self_distance"] is None:
            sd, sp = "-", "no pair checked"
        else:
            sd = f"{r['self_distance']:.4f}"
            sp = f"{r['self_pair'][0]} / {r['self_pair'][1]}, {r['self_time']:.2f}"
        lines.append(
            f"| {r['arm']} | {'-' if r.get('seed') is None else r['seed']} | {fz} | {fl} | {fw} "
            f"| {sd} | {sp} | {'yes' if r['ok'] else 'no'} "
            f"| {r['build_s']:.2f} | {r['check_s']:.3f} | {r['samples']} | "
            + _mesh_cells(r.get("meshes"))
        )
    passed = sum(r["ok"] for r in rows)
    raw = [r["raw_ok"] for r in rows if r.get("raw_ok") is not None]
    held = sum(_mesh_keeps(r.get("meshes"), r["clearance"]) for r in rows if r["ok"])
    lines += ["", f"{passed} of {len(rows)} default references pass; the generator's own "
              f"seed 0, the default before the check, passes on {sum(raw)} of the {len(raw)} "
              "arms whose default is the Fourier generator's. On the URDF's meshes, at samples "
              f"twice as fine, {held} of the {passed} that pass keep both clearances.",
              ""]  # fmt: skip
    paths = [p for r in rows for p in r.get("tool_paths", [])]
    if paths:
        built = [p for p in paths if "error" not in p]
        ok = sum(p["ok"] for p in built)
        lines += [
            "### Tool paths",
            "",
            "`--trajectory circle` and `eight` with their defaults, on every arm where they build",
            "(from the most manipulable of the start configurations that stand clear whose path",
            f"keeps the clearances): {ok} of the {len(built)} that build pass.",
            "",
            "| arm | path | least height (m) | least pair distance (m) | passes "
            "| height on the meshes (m) | pair on the meshes (m) |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in built:
            fl = "none" if p["floor_height"] is None else (
                "-" if p["floor"] is None else f"{p['floor']:.3f}")  # fmt: skip
            sd = "-" if p["self_distance"] is None else f"{p['self_distance']:.4f}"
            lines.append(
                f"| {p['arm']} | {p['path']} | {fl} | {sd} | "
                f"{'yes' if p['ok'] else 'no'} | " + _mesh_cells(p.get("meshes"))
            )
        kept = sum(_mesh_keeps(p.get("meshes"), p["clearance"]) for p in built if p["ok"])
        lines += ["", f"On the URDF's meshes, {kept} of the {ok} that pass keep both clearances."]
        failed = [p for p in paths if "error" in p]
        if failed:
            lines += ["", "Where they do not build: " + "; ".join(
                f"{p['arm']} {p['path']} ({p['error']})" for p in failed) + "."]  # fmt: skip
        lines.append("")
    done = [r for r in rows if "checked" in r and "skipped" not in r["checked"]]
    if done:
        good = [r for r in done if "error" not in r["checked"]]
        lines += [
            "### The checked default",
            "",
            "`rbfnn.trajectories.checked_reference(robot)`: the generator's candidate centres",
            "that keep both clearances standing still, tried from the best conditioned on, and",
            "seeds from 0 until a reference keeps them over its whole period (at most 32 seeds).",
            "It is the default of `rbfnn run` and `ExperimentConfig` with no seed; `run.json`",
            "records its seed. Where no seed passes, the default is seed 0's reference, with a",
            "warning. tries: references checked; seed 0's own: the generator's seed 0 reference",
            "itself; time: the whole search with the geometry's cache warm, not read from the",
            "search's own cache (a later run of the same arm and settings reads the result kept",
            "on disk, `checked_reference(cache=True)`). It passes on "
            f"{len(good)} of the {len(done)}",
            "arms whose default is the Fourier generator's.",
            "",
            "| arm | seed | tries | least height (m) | least pair distance (m) | seed 0's own "
            "| time (s) |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in done:
            c = r["checked"]
            if "error" in c:
                lines.append(f"| {r['arm']} | - | - | {c['error']} | | | {c['seconds']:.1f} |")
                continue
            fl = "none" if c["floor_height"] is None else f"{c['floor']:.3f}"
            sd = "-" if c["self_distance"] is None else f"{c['self_distance']:.4f}"
            own = "yes" if c["same_as_default"] else "no"
            lines.append(f"| {r['arm']} | {c['seed']} | {c['tried']} | {fl} | {sd} | {own} | "
                         f"{c['seconds']:.1f} |")  # fmt: skip
        lines.append("")
    lines += [
        "## How the check works",
        "",
        "- **Geometry** (`rbfnn.robots.collision`): each collision mesh becomes its outer",
        "  polytope, the intersection of the half-spaces supporting it in 98 fixed directions. It",
        "  contains the mesh, so its distances never exceed the mesh's; it is at most",
        "  `R (sec theta - 1)` larger (theta = 0.264 rad for the set: 3.6 mm on a 10 cm link).",
        "  Boxes, cylinders, spheres and capsules stay as they are. A moving link with mass and",
        "  no collision geometry gets the polytope of its visual meshes, or else the box of its",
        "  inertia, with a warning naming it; an inertia lighter than 100 kg/m^3 is a",
        "  placeholder and gets none. The polytopes fill a mesh's concavities: where the check",
        "  on them fails, it is made again with a pair whose polytopes come within the",
        "  self-clearance plus 1 mm measured on the URDF's own meshes (coal's BVH distance; the",
        "  other side keeps its shape where it has no mesh). PR2's forearm and upper arm overlap",
        "  by 5 cm as polytopes and keep 1 cm as meshes. The checked default and the tool paths'",
        "  starts are searched on the polytopes, and only where that finds nothing on the",
        "  meshes: an arm whose polytopes keep clear keeps the reference they give.",
        "- **Pairs** (`rbfnn.robots.acm`): left out are links a joint connects, pairs in contact",
        "  at the neutral configuration, within the self-clearance in 95 % of 10,000 random",
        "  configurations (MoveIt's rule, in contact, at a clearance of zero), or never within it",
        '  in any of them. The rules judge the polytopes: "never" leaves out only pairs whose',
        '  polytopes keep clear, and "default" and "always" may leave out a pair whose meshes',
        "  would keep clear. `--srdf FILE` replaces the matrix.",
        "  Bodies that do not move with the joints (a base, a torso, a locked arm) are obstacles",
        "  like any other link.",
        "- **Floor**: the plane the base's own geometry stands on; the base and the first moving",
        "  links are left out of its check. The double pendulums, FingerEdu, Talos's arm, the",
        "  generated chains and the paper arm have none by default (`rbfnn.Robot.no_floor` says",
        "  why). `--floor Z` and `--no-floor` change it; `--surroundings FILE` adds boxes and",
        "  spheres, kept at the floor's clearance.",
        "- **Sampling** (`rbfnn.trajectories.clearance`): the next sample is `max(margin, 1 mm) /",
        "  V` later, V bounding every point's speed, so the clearance holds between samples; on",
        "  the meshes a pair's own margin counts at its own bound `V_p`, the speed of the joints",
        "  between its two links only (a wrist's parts that keep a few millimetres apart are",
        "  followed at the wrist's speed). A quasi-periodic reference is checked over its",
        "  metrics window only.",
        "- **Cost**: the geometry and the matrix are cached on disk (`$RBFNN_CACHE_DIR`, else",
        "  `~/.cache/rbfnn`), and so is the checked default's search (keyed by the URDF, the",
        "  model's inertias and limits, the matrix and the settings); exact distances are",
        "  computed only where the bounding spheres' gap can be the least.",
        "",
        "## What a run refuses",
        "",
        "A reference that breaks a clearance is refused before the run, in one line naming the",
        "time, the link or pair and the distance: an explicit `--seed`, a tool path, a waypoint",
        "cycle, a recorded file, or a trajectory given to `rbfnn.experiment.build(config,",
        "trajectory=)` by its coefficients (`rbfnn.experiment.check_reference`). UR5's old",
        "default, the generator's seed 0, as a CSV:",
        "",
        "    rbfnn: error: ur5: the recorded reference old.csv breaks its clearance: at",
        "    t = 0.000 s the link 'wrist_1_link' is 0.5895 m below the floor (z = -0.0030 m in",
        "    the base frame); its clearance is 0.02 m. Give --allow-collision",
        "    (allow_collision=True) to run it anyway.",
        "",
        "`--allow-collision` runs it, with the same line as a warning; the joint limits still",
        "hold. The viewer draws the floor, and a shape closer than its clearance in red.",
        "",
    ]
    stand = [r for r in rows if r["stand_ins"]]
    if stand:
        lines.append("Links given a stand-in (mass but no collision geometry):")
        lines.append("")
        for r in stand:
            lines.append(f"- {r['arm']}: " + ", ".join(f"{k} ({v})" for k, v in
                                                       r["stand_ins"].items()))  # fmt: skip
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--arms", default=None, help="comma-separated arms (default: every one)")
    p.add_argument("--json", default=None, help="write the rows here")
    p.add_argument("--doc", default=None, help="write the Markdown page here")
    p.add_argument("--from-json", default=None, help="render --doc from an earlier --json")
    args = p.parse_args(argv)
    if args.from_json:
        doc = json.loads(Path(args.from_json).read_text())
        rows, meta = doc["rows"], doc["meta"]
    else:
        names = args.arms.split(",") if args.arms else arms()
        os.environ["RBFNN_CACHE_DIR"] = tempfile.mkdtemp(prefix="rbfnn-clearance-")
        from tqdm import tqdm

        rows = [measure(a) for a in tqdm(names, desc="clearance", unit="arm")]
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, cwd=Path(__file__).parent).stdout.strip()  # fmt: skip
        meta = {
            "command": "python benchmarks/clearance.py"
            + (f" --arms {args.arms}" if args.arms else ""),
            "date": time.strftime("%Y-%m-%d"),
            "machine": f"{os.cpu_count()} cores ({platform.machine()}, {platform.system()})",
            "commit": commit or "unknown",
        }
        if args.json:
            write_json(args.json, {"meta": meta, "rows": rows})
    text = render(rows, meta)
    if args.doc:
        write_text(args.doc, text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
