"""Learning with a rotor inertia the model lacks: the tables of docs/unknown_inertia.md.

    python benchmarks/unknown_inertia.py [--arms ur5,panda] [--loops armature-0.1,industrial]
                                         [--controllers pd,rbfnn-o] [--duration 300] [--seed S]
                                         [--json docs/unknown_inertia.json]
                                         [--doc docs/unknown_inertia.md] [--budget MIN]

Issue 28, "Done when", "With nothing identified": under ``--armature 0.02`` and ``--armature
0.1`` (exact state; A kg m^2 on every joint of the plant only) and under ``--profile
industrial`` (2^17 counts, differenced velocity, one tick of command delay, 0.02 kg m^2 of
rotor unknown to the model), RBFNN-O, RBFNN-L, ILC and Slotine-Li finish 300 s without
diverging, and on each joint their MATE ends at most PD's on the same loop, on every
registered arm where PD finishes. RBFNN-O still learns where it can: on UR5, Panda and Kinova
under ``--armature 0.1`` its worst joint ends at most PD's worst joint / 5.

Each run is ``rbfnn run --robot ARM --controller CTRL [LOOP] --duration D --seed S`` with every
other setting at its default (the controller's learning guard on), built with
:func:`rbfnn.experiment.build` and run with ``on_divergence="return"``, one at a time in this
process. Per run it records the status, the MATE of each joint over the last period
(``Experiment.metrics_doc``), the trend verdict, the learning guard's events
(``Result.meta["guard"]``) and the wall time.

A run *finishes* when its status is ``"success"`` and no rotary joint's last-period MATE is at
or above :data:`PI_LIKE` rad: a wrist that spins, or a joint that settles "at pi", has not
finished, whatever the velocity bound says. RBFNN-L's lattice (3 levels per input) does not fit
on arms of more than 4 joints: such a run is recorded as "n/a (lattice too large)", not as a
failure.

The results go to ``--json`` after every run, and a run already there (same arm, loop,
controller, duration and seed) is not run again unless ``--redo`` is given: the study is
resumable, and a later call with other arms or controllers adds to the same file. Each run
records the commit it ran at and the files of ``framework/`` and ``robots/`` that differed.
``--doc`` rewrites the tables of the page (between its ``<!-- tables -->`` markers) from
everything in the file; ``--from-json`` does only that. ``--budget`` stops starting new runs
after that many minutes of wall time.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import shlex
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import rbfnn
from rbfnn.bench.pages import MARK, add_page_options, rewrite_tables
from rbfnn.commands.args import name_list
from rbfnn.errors import ParameterError, RbfnnError
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.progress import bar
from rbfnn.robots import available

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: (key, label, ExperimentConfig settings)
LOOPS = (
    ("armature-0.02", "armature 0.02", {"armature": 0.02}),
    ("armature-0.1", "armature 0.1", {"armature": 0.1}),
    ("industrial", "industrial", {"profile": "industrial"}),
)
LOOP_KEYS = tuple(k for k, _, _ in LOOPS)
LABELS = {k: label for k, label, _ in LOOPS}
#: The rbfnn run options of each loop (for the page).
CLI = {"armature-0.02": "--armature 0.02", "armature-0.1": "--armature 0.1",
       "industrial": "--profile industrial"}  # fmt: skip
#: (registry name, row name)
CONTROLLERS = (
    ("pd", "PD"),
    ("rbfnn-o", "RBFNN-O"),
    ("rbfnn-l", "RBFNN-L"),
    ("ilc", "ILC"),
    ("slotine-li", "Slotine-Li"),
)
NAMES = dict(CONTROLLERS)
LEARNERS = tuple(c for c, _ in CONTROLLERS if c != "pd")
#: A rotary joint whose last-period MATE is at or above this (rad) has not finished.
PI_LIKE = 3.0
#: The target of RBFNN-O against PD: its worst joint at most PD's worst joint / this.
LEARN_FACTOR = 5.0
TARGET_ARMS = ("ur5", "panda", "kinova")
TARGET_LOOP = "armature-0.1"
NA_LATTICE = "n/a (lattice too large)"
DEFAULT_JSON = ROOT / "docs" / "unknown_inertia.json"
PAGE_HEAD = """# Learning with a rotor inertia the model lacks

No URDF carries a motor's rotor inertia, so every real arm moves more inertia than its model
says. This page measures what the learning controllers do then, with nothing identified and
nothing declared: issue 28, "Done when", "With nothing identified". Every figure below is
written by `benchmarks/unknown_inertia.py` (its docstring says what it runs); do not edit the
tables by hand, run the script with `--doc docs/unknown_inertia.md` (or `--from-json`).

"""


def default_arms() -> list[str]:
    """Every arm ``rbfnn.robots.available()`` lists by name (not the generated chains)."""
    return [name for name in available() if "<" not in name]


def key_of(arm: str, loop: str, controller: str, duration: float, seed: int | None) -> str:
    return f"{arm}|{loop}|{controller}|{duration:g}|{seed}"


def run_key(r: dict) -> str:
    return key_of(r["arm"], r["loop"], r["controller"], r["duration"], r["seed"])


def config(
    arm: str, loop: str, controller: str, duration: float, seed: int | None
) -> ExperimentConfig:
    settings = next(s for k, _, s in LOOPS if k == loop)
    return ExperimentConfig(robot=arm, controller=controller, duration=duration, seed=seed,
                            **settings)  # fmt: skip


def run_one(arm: str, loop: str, controller: str, duration: float, seed: int | None) -> dict:
    """One run and its figures. A diverged run is a result; an error is recorded with its
    message (RBFNN-L's lattice too large as :data:`NA_LATTICE`)."""
    base = {"arm": arm, "loop": loop, "controller": controller, "duration": duration,
            "seed": seed}  # fmt: skip
    t0 = time.perf_counter()
    cfg = config(arm, loop, controller, duration, seed)
    try:
        exp = build(cfg)
        res = exp.run(on_divergence="return")
    except ParameterError as exc:
        wall = time.perf_counter() - t0
        status = "n/a" if controller == "rbfnn-l" and "lattice" in str(exc) else "error"
        return {**base, "status": status, "message": str(exc), "MATE": [], "wall_s": wall}
    except Exception as exc:  # any other failure: recorded, so the other runs go on
        wall = time.perf_counter() - t0
        return {**base, "status": "error", "message": f"{type(exc).__name__}: {exc}",
                "MATE": [], "wall_s": wall}  # fmt: skip
    wall = time.perf_counter() - t0
    robot = exp.robot
    if len(res):
        doc = exp.metrics_doc(res)
        mate, verdict = doc["MATE"], doc["trend"]
        worst_by_period = [max(m) for m in doc["MATE_by_period"]]
    else:
        mate, verdict, worst_by_period = [float("nan")] * robot.nv, None, []
    guard = res.meta.get("guard")
    return {
        **base,
        "status": res.status,
        "message": res.message,
        "t_end": float(res.t[-1]) if len(res) else 0.0,
        "nv": robot.nv,
        "joints": [robot.velocity_joint(i) for i in range(robot.nv)],
        "prismatic": [bool(p) for p in robot.prismatic],
        "period_s": exp.step,
        "MATE": list(map(float, mate)),
        "worst_by_period": worst_by_period,
        "trend": verdict,
        "guard": None if guard is None else guard["events"],
        "wall_s": wall,
        "config": cfg.to_dict(),
    }


def finishes(r: dict | None) -> bool | None:
    """Whether a run finished (see the module's notes); None for no run or RBFNN-L n/a."""
    if r is None or r["status"] == "n/a":
        return None
    if r["status"] != "success" or not r["MATE"]:
        return False
    mate = np.asarray([np.nan if m is None else m for m in r["MATE"]], dtype=float)
    if not np.isfinite(mate).all():
        return False
    rotary = ~np.asarray(r["prismatic"], dtype=bool)
    return not bool((mate[rotary] >= PI_LIKE).any())


def why_not(r: dict) -> str:
    """Why a run did not finish, in a few words."""
    if r["status"] == "diverged":
        return f"diverged at {r['t_end']:.0f} s"
    if r["status"] != "success":
        return r["status"] + (f": {r['message']}" if r.get("message") else "")
    mate = [np.nan if m is None else m for m in r["MATE"]]
    bad = [f"{j} {m:.3g} rad" for j, m, p in zip(r["joints"], mate, r["prismatic"], strict=True)
           if not p and not m < PI_LIKE]  # fmt: skip
    return f"MATE >= {PI_LIKE:g} on " + ", ".join(bad)


def worst(r: dict | None) -> tuple[float, str] | None:
    """The worst joint's MATE and its joint, of a run with figures."""
    if r is None or not r["MATE"] or any(m is None for m in r["MATE"]):
        return None
    i = int(np.argmax(r["MATE"]))
    return float(r["MATE"][i]), r["joints"][i]


def ratio(r: dict | None, pd: dict | None) -> tuple[float, str] | None:
    """The largest over joints of the run's MATE over PD's, and its joint."""
    if worst(r) is None or worst(pd) is None:
        return None
    x = np.asarray(r["MATE"]) / np.asarray(pd["MATE"])
    i = int(np.argmax(x))
    return float(x[i]), r["joints"][i]


def guard_summary(r: dict | None) -> str:
    """``"2 corner, 1 rate on wrist_3_joint, elbow_joint"``, or ``"-"`` when it did not act."""
    events = (r or {}).get("guard") or []
    if not events:
        return "-"
    counts: dict[str, int] = {}
    for ev in events:
        counts[ev["action"]] = counts.get(ev["action"], 0) + 1
    joints = list(dict.fromkeys(ev["joint"] for ev in events))
    what = ", ".join(f"{n} {a}" for a, n in counts.items())
    return f"{what} on {', '.join(joints)}"


def fmt_ratio(x: float) -> str:
    """A ratio to PD: 3 significant digits, more where a ratio above 1 would read "1"."""
    text = f"{x:.3g}"
    return f"{x:.4f}" if x > 1.0 and float(text) <= 1.0 else text


def fmt(x: float | None) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.2e}"


def trend_of(r: dict | None) -> str:
    t = (r or {}).get("trend")
    if not t:
        return "-"
    drift = t.get("drifting_joints") or []
    return t["state"] + (f" ({', '.join(drift)})" if drift else "")


def short_cell(r: dict | None, pd: dict | None) -> str:
    """A cell of the overview: finishes, max ratio to PD, guard actions."""
    if r is None:
        return ""
    if r["status"] == "n/a":
        return "n/a"
    ok = finishes(r)
    if not ok:
        return f"**no**: {why_not(r)}"
    q = ratio(r, pd) if r["controller"] != "pd" else None
    g = len(r.get("guard") or [])
    out = "yes" if q is None else f"yes, {fmt_ratio(q[0])}"
    if q is not None and q[0] > 1.0:
        out = f"**{out}**"
    return out + (f" ({g} g)" if g else "")


def index(runs: list[dict], duration: float, seed: int | None) -> dict[tuple, dict]:
    return {(r["arm"], r["loop"], r["controller"]): r for r in runs
            if r["duration"] == duration and r["seed"] == seed}  # fmt: skip


def cases(by: dict, arms: list[str]) -> list[dict]:
    """Every learning run that did not finish, or finished above PD on some joint, where PD
    has a run; with each joint above PD."""
    out = []
    for arm in arms:
        for loop in LOOP_KEYS:
            pd = by.get((arm, loop, "pd"))
            for c in LEARNERS:
                r = by.get((arm, loop, c))
                if r is None or r["status"] == "n/a":
                    continue
                above = []
                if worst(r) is not None and worst(pd) is not None:
                    for j, m, mp in zip(r["joints"], r["MATE"], pd["MATE"], strict=True):
                        if m > mp:
                            above.append((j, m, mp))
                if finishes(r) and not above:
                    continue
                out.append({"run": r, "pd": pd, "above": above})
    return out


def tables(runs: list[dict], settings: dict) -> str:
    """The Markdown of the page's tables, from every run of ``duration`` and ``seed``."""
    d, seed = settings["duration"], settings["seed"]
    by = index(runs, d, seed)
    seen = {r["arm"] for r in by.values()}
    arms = [a for a in default_arms() if a in seen] + sorted(seen - set(default_arms()))
    n = sum(1 for r in by.values() if r["status"] != "n/a")
    wall = sum(r["wall_s"] for r in by.values())
    reference = "the checked default reference" if seed is None else f"reference seed {seed}"
    lines = [
        f"Defaults of `rbfnn run` (1 kHz, the arm's default reference, gains and rules, the "
        f"learning guard on), {d:g} s per run, {reference}; MATE over the last period "
        f"of the true state, rad. {n} runs on {len(arms)} arms, {wall / 60:.0f} min of wall time "
        "in all, one run at a time.",
        "",
        "Loops: " + "; ".join(f"{LABELS[k]} = `{CLI[k]}`" for k in LOOP_KEYS) + ". A run "
        f"finishes when it did not diverge and no rotary joint's MATE is at or above "
        f"{PI_LIKE:g} rad (a wrist that spins, or a joint at pi).",
        "",
        "Made by:",
        "",
    ]
    for inv in settings["invocations"]:
        lines.append(f"- `{inv['command']}` on {inv['date']}, {inv['machine']}, "
                     f"{describe_code(inv.get('code'))}: {inv['runs']} runs in "
                     f"{inv['wall_s'] / 60:.1f} min")  # fmt: skip
    codes = list(dict.fromkeys(describe_code(r.get("code")) for r in by.values()))
    if len(codes) > 1:
        lines += ["", f"These runs span {len(codes)} versions of the code (above): where the "
                  "learning guard changed between them, rows of one arm may compare runs of "
                  "different guards. Each run's version is in the JSON (`code`)."]  # fmt: skip
    lines += [
        "",
        "### Overview",
        "",
        "Each cell: whether the run finishes and, for a learner, the largest over joints of its "
        "MATE over PD's on the same loop (the target: at most 1; in bold where above), with "
        "the number of the guard's actions (g). n/a: RBFNN-L's lattice does not fit the arm.",
        "",
        "| arm | loop | PD | " + " | ".join(NAMES[c] for c in LEARNERS) + " |",
        "|---|---|---|" + "---|" * len(LEARNERS),
    ]
    for arm in arms:
        for loop in LOOP_KEYS:
            pd = by.get((arm, loop, "pd"))
            row = [by.get((arm, loop, c)) for c in ("pd", *LEARNERS)]
            if all(r is None for r in row):
                continue
            cells = [short_cell(r, pd) for r in row]
            lines.append(f"| {arm} | {LABELS[loop]} | " + " | ".join(cells) + " |")
    lines.append("")
    for c in LEARNERS:
        rows = [(arm, loop) for arm in arms for loop in LOOP_KEYS if (arm, loop, c) in by]
        if not rows:
            continue
        lines += [
            f"### {NAMES[c]}",
            "",
            "| arm | loop | PD finishes | PD worst joint | finishes | worst joint | "
            "max MATE / PD's (joint) | trend | guard's actions | wall (s) |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for arm, loop in rows:
            r, pd = by[(arm, loop, c)], by.get((arm, loop, "pd"))
            pdw = worst(pd)
            pd_cells = ["-" if pd is None else ("yes" if finishes(pd) else f"no: {why_not(pd)}"),
                        "-" if pdw is None else f"{fmt(pdw[0])} ({pdw[1]})"]  # fmt: skip
            if r["status"] == "n/a":
                lines.append(f"| {arm} | {LABELS[loop]} | " + " | ".join(pd_cells)
                             + f" | {NA_LATTICE} |" + " - |" * 5)  # fmt: skip
                continue
            w, q = worst(r), ratio(r, pd)
            lines.append(
                f"| {arm} | {LABELS[loop]} | "
                + " | ".join(pd_cells)
                + " | "
                + ("yes" if finishes(r) else f"**no**: {why_not(r)}")
                + " | "
                + ("-" if w is None else f"{fmt(w[0])} ({w[1]})")
                + " | "
                + ("-" if q is None else f"{fmt_ratio(q[0])} ({q[1]})")
                + " | "
                + f"{trend_of(r)} | {guard_summary(r)} | {r['wall_s']:.0f} |"
            )
        lines.append("")
    lines += target_table(by)
    lines += cases_list(by, arms)
    return "\n".join(lines) + "\n"


def target_table(by: dict) -> list[str]:
    """RBFNN-O's worst joint against PD's worst joint / 5 on the target arms."""
    lines = [
        "### RBFNN-O still learns",
        "",
        f"Under {LABELS[TARGET_LOOP]}: RBFNN-O's worst joint against PD's worst joint / "
        f"{LEARN_FACTOR:g} (the target).",
        "",
        f"| arm | RBFNN-O worst joint | PD worst joint | PD / {LEARN_FACTOR:g} | PD / RBFNN-O | "
        "met |",
        "|---|---|---|---|---|---|",
    ]
    for arm in TARGET_ARMS:
        o, p = by.get((arm, TARGET_LOOP, "rbfnn-o")), by.get((arm, TARGET_LOOP, "pd"))
        if o is None or p is None:
            continue
        wo, wp = worst(o), worst(p)
        if wo is None or wp is None:
            lines.append(f"| {arm} | {why_not(o)} | - | - | - | no |")
            continue
        met = finishes(o) and wo[0] <= wp[0] / LEARN_FACTOR
        lines.append(f"| {arm} | {fmt(wo[0])} ({wo[1]}) | {fmt(wp[0])} ({wp[1]}) | "
                     f"{fmt(wp[0] / LEARN_FACTOR)} | {wp[0] / wo[0]:.3g} | "
                     f"{'yes' if met else 'no'} |")  # fmt: skip
    return lines + [""]


def cases_list(by: dict, arms: list[str]) -> list[str]:
    """Every learning run that did not finish or ended above PD on some joint."""
    found = cases(by, arms)
    lines = ["### Where a learner did not finish or ended above PD", ""]
    if not found:
        return lines + ["None among the runs above.", ""]
    for case in found:
        r, pd = case["run"], case["pd"]
        head = f"- {r['arm']}, {LABELS[r['loop']]}, {NAMES[r['controller']]}: "
        parts = []
        if not finishes(r):
            parts.append(f"does not finish ({why_not(r)})")
        if case["above"]:
            parts.append(
                "above PD on "
                + ", ".join(
                    f"{j} ({fmt(m)} against {fmt(mp)}, {fmt_ratio(m / mp)}x)"
                    for j, m, mp in case["above"]
                )
            )
        if pd is not None and not finishes(pd):
            parts.append(f"PD does not finish either ({why_not(pd)})")
        parts.append(f"trend {trend_of(r)}; guard: {guard_summary(r)}")
        lines.append(head + "; ".join(parts) + ".")
        for ev in (r.get("guard") or [])[:12]:
            lines.append(f"  - t = {ev['t']:.1f} s, {ev['joint']}: {ev['action']} (period "
                         f"{ev['period'] + 1} MATE {ev['mate']:.3g} against best "
                         f"{ev['best']:.3g}; corner {ev['corner']:.3g} 1/s, rate x"
                         f"{ev['scale']:.3g})")  # fmt: skip
        if len(r.get("guard") or []) > 12:
            lines.append(f"  - ... {len(r['guard']) - 12} more in the JSON")
    return lines + [""]


def load(path: Path) -> dict:
    if path.exists():
        return json.loads(path.read_text())
    return {"settings": {"invocations": []}, "runs": []}


def save(path: Path, data: dict) -> None:
    write_json(path, jsonable(data))


def machine() -> str:
    return f"{os.cpu_count()} cores ({platform.machine()}, {platform.system()})"


def code_state() -> dict:
    """The commit of the working tree and the files of ``framework/`` and ``robots/`` that
    differ from it (other developers may be editing them while the study runs)."""
    import subprocess

    def git(*cmd: str) -> str:
        try:
            out = subprocess.run(["git", *cmd], cwd=ROOT, capture_output=True, text=True)
        except OSError:
            return ""
        return out.stdout.strip() if out.returncode == 0 else ""

    status = git("status", "--porcelain", "--", "framework", "robots")
    return {"commit": git("rev-parse", "--short", "HEAD") or None,
            "dirty": [line.split(maxsplit=1)[-1] for line in status.splitlines()]}  # fmt: skip


def describe_code(code: dict | None) -> str:
    if not code or not code.get("commit"):
        return "code version not recorded"
    if code.get("dirty") is None:
        return f"at commit {code['commit']} (uncommitted changes not recorded)"
    if not code["dirty"]:
        return f"at commit {code['commit']}"
    return f"at commit {code['commit']} with uncommitted changes to {', '.join(code['dirty'])}"


def report(data: dict, duration: float, seed: int | None, doc: str | None) -> str:
    settings = {**data["settings"], "duration": duration, "seed": seed}
    text = tables(data["runs"], settings)
    if doc:
        page = Path(doc)
        if not page.exists():
            write_text(page, PAGE_HEAD + MARK + "\n" + MARK + "\n")
        rewrite_tables(page, text, MARK)
    return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--arms", type=name_list, default=None,
                   help="comma-separated arms (default: every arm rbfnn robots lists)")  # fmt: skip
    p.add_argument("--loops", type=name_list, default=list(LOOP_KEYS),
                   help=f"comma-separated loops, of {', '.join(LOOP_KEYS)}")  # fmt: skip
    p.add_argument("--controllers", type=name_list, default=[c for c, _ in CONTROLLERS],
                   help="comma-separated controllers, of "
                   f"{', '.join(c for c, _ in CONTROLLERS)} (default: all)")  # fmt: skip
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per run")
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="the reference's seed (default: each arm's checked default)",
    )
    p.add_argument("--json", default=str(DEFAULT_JSON), metavar="FILE",
                   help="the results, read to resume and written after every run "
                   "(default: docs/unknown_inertia.json)")  # fmt: skip
    p.add_argument("--budget", type=float, default=None, metavar="MIN",
                   help="start no new run after this many minutes of wall time")  # fmt: skip
    p.add_argument("--redo", action="store_true",
                   help="run the selected runs again even where the JSON has them (after a "
                   "change of the code), replacing them")  # fmt: skip
    add_page_options(p, from_json=True)
    args = p.parse_args(argv)
    if args.jobs not in (None, 1):
        p.error("the runs go one at a time in this process: --jobs must be 1")
    for given, known, what in ((args.loops, LOOP_KEYS, "loop"),
                               (args.controllers, NAMES, "controller")):  # fmt: skip
        bad = sorted(set(given) - set(known))
        if bad:
            p.error(f"unknown {what}(s) {', '.join(bad)}; known: {', '.join(known)}")
    if args.from_json:
        data = load(Path(args.from_json))
        print(report(data, args.duration, args.seed, args.doc))
        return 0
    arms = args.arms or default_arms()
    path = Path(args.json)
    data = load(path)
    done = {run_key(r): i for i, r in enumerate(data["runs"])}

    def pending(a: str, k: str, c: str) -> bool:  # not yet run, or an error to try again
        i = done.get(key_of(a, k, c, args.duration, args.seed))
        return args.redo or i is None or data["runs"][i]["status"] == "error"

    todo = [(a, k, c) for a in arms for k in LOOP_KEYS if k in args.loops
            for c, _ in CONTROLLERS if c in args.controllers and pending(a, k, c)]  # fmt: skip
    print(f"{len(todo)} runs to do, {len(data['runs'])} in {path}.", file=sys.stderr)
    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    t0 = time.perf_counter()
    code = code_state()
    count = 0
    progress = bar(len(todo), "unknown inertia", unit="run")
    try:
        for arm, loop, ctrl in todo:
            if args.budget is not None and time.perf_counter() - t0 > 60.0 * args.budget:
                print(f"\nBudget of {args.budget:g} min spent; stopping.", file=sys.stderr)
                break
            progress.set_postfix_str(f"{arm} {loop} {ctrl}")
            rec = {**run_one(arm, loop, ctrl, args.duration, args.seed), "code": code}
            k = run_key(rec)
            if k in done:
                data["runs"][done[k]] = rec
            else:
                done[k] = len(data["runs"])
                data["runs"].append(rec)
            count += 1
            save(path, data)
            progress.update(1)
    finally:
        progress.close()
        if count:
            data["settings"]["invocations"].append({
                "command": "python benchmarks/unknown_inertia.py " + shlex.join(
                    sys.argv[1:] if argv is None else argv),
                "date": _dt.date.today().isoformat(),
                "machine": machine(),
                "runs": count,
                "wall_s": time.perf_counter() - t0,
                "rbfnn": rbfnn.__version__,
                "code": code,
            })  # fmt: skip
            save(path, data)
    text = report(data, args.duration, args.seed, args.doc)
    print(text)
    by = index(data["runs"], args.duration, args.seed)
    bad = [r for r in by.values() if r["status"] == "error"]
    for r in bad:
        print(f"{r['arm']} / {r['loop']} / {r['controller']}: {r['message']}", file=sys.stderr)
    return int(bool(bad))


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RbfnnError as exc:  # bad input: one line
        sys.exit(f"unknown_inertia: error: {exc}")
