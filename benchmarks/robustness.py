"""Every controller in the loop a real arm sees: the tables of docs/robustness.md.

    python benchmarks/robustness.py [--out rbfnn-robustness] [--duration 300] [--jobs 2]
                                    [--doc docs/robustness.md] [--figure docs/robustness.png]

Rows: PD, PID, MBFF, computed torque, Slotine-Li, ILC, RBFNN-L where its lattice fits (3 levels
per input, as in benchmarks/baselines.py: the paper arm's 729 nodes) and RBFNN-O, each with
``rbfnn run``'s defaults (1 kHz, the arm's default reference, gains and rules) for
``--duration`` seconds. Loops (:data:`LOOPS`): the ideal one; each condition of a real loop
alone (an encoder and a differenced velocity, position noise, a velocity sensor, a delay on
either side, a rotor inertia, a slew limit, a motor's torque-speed envelope); the
``industrial`` and ``hobby`` profiles (:mod:`rbfnn.engine.profiles`) whole; and, where a target
of docs/robustness.md is checked, each profile with its rotor inertia moved: into the
controllers' model (industrial) or out of it (hobby). Each run is the same run as
``rbfnn run --robot ARM --controller CTRL`` with the loop's options (:func:`cli_options`, and
the gains it records as ``--param``); the controllers of one arm and loop are stepped together by
:func:`rbfnn.simulate_batch`, which equals the runs one by one to rounding.
:data:`DEFAULT_LOOPS` and :data:`DEFAULT_ROWS` say which loops and controllers each arm runs.

Per run: the MATE of each joint over the last period (of the true state), and its ratio to the
same controller on the ideal loop. Then one ``--long-duration`` run of each learning controller
under 1e-4 rad of position noise on the paper arm and UR5, with the largest learned value over
time (RBFNN's weights, Slotine-Li's parameters, ILC's table) and the MATE period by period.
``--doc`` rewrites the tables of that page (between its ``<!-- tables -->`` markers).
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import rbfnn
from rbfnn.bench.pages import add_page_options, rewrite_tables
from rbfnn.commands.args import name_list
from rbfnn.engine.profiles import PROFILES, loop_lag
from rbfnn.errors import RbfnnError
from rbfnn.experiment import ExperimentConfig, build, build_robot, build_trajectory
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.metrics import mate_by_period, trend
from rbfnn.nodes import lattice_size
from rbfnn.parallel import default_jobs, run_tasks

HERE = Path(__file__).resolve().parent
#: Arms by table name: a registered name, or a URDF of benchmarks/urdf.
ARM_SOURCES = {"desktop_servo": str(HERE / "urdf" / "desktop_servo.urdf")}
#: (row, registry name, parameters)
CONTROLLERS = (
    ("PD", "pd", {}),
    ("PID", "pid", {}),
    ("MBFF", "mbff", {}),
    ("CTC", "ctc", {}),
    ("Slotine-Li", "slotine-li", {}),
    ("ILC", "ilc", {}),
    ("RBFNN-L", "rbfnn-l", {}),
    ("RBFNN-O", "rbfnn-o", {}),
)
LEARNERS = ("RBFNN-O", "RBFNN-L", "Slotine-Li", "ILC")
#: The largest lattice RBFNN-L is run with (nodes): the paper arm's 3^6 fits, 3^15 does not.
LATTICE_CAP = 2_000_000
#: Seconds in which the slew limit lets the torque go from zero to the effort limit.
SLEW_TIME = 0.01
#: The no-load speed of the envelope condition over the reference's peak speed, per joint.
SPEED_FACTOR = 2.0
#: (key, label, loop settings by ExperimentConfig's names); "slew" and "envelope" are rules
#: of the arm and its reference (:func:`loop_settings`).
LOOPS = (
    ("ideal", "ideal loop", {}),
    ("enc17", "2^17 counts, diff", {"encoder_counts": 2**17, "velocity": "diff"}),
    ("enc14", "2^14 counts, diff", {"encoder_counts": 2**14, "velocity": "diff"}),
    ("enc17-200", "2^17 counts, diff:200", {"encoder_counts": 2**17, "velocity": "diff:200"}),
    ("noise", "1e-4 rad noise, diff:100", {"position_noise": 1e-4, "velocity": "diff:100"}),
    ("vsensor", "velocity sensor, 1e-3 rad/s", {"velocity": "sensor", "velocity_noise": 1e-3}),
    ("sdelay1", "sensor delay 1 tick", {"sensor_delay": 1}),
    ("cdelay1", "command delay 1 tick", {"command_delay": 1}),
    ("cdelay2", "command delay 2 ticks", {"command_delay": 2}),
    ("armature", "armature 0.05 kg m^2", {"armature": 0.05}),
    ("slew", "slew: effort limit in 10 ms", {}),
    ("envelope", "no-load speed 2x peak", {}),
    ("industrial", "industrial profile", {"profile": "industrial"}),
    ("industrial-model", "industrial, rotor inertia in the model",
     {"profile": "industrial", "armature": 0.0,
      "model_armature": PROFILES["industrial"]["armature"]}),
    ("hobby", "hobby profile", {"profile": "hobby"}),
    ("hobby-unknown", "hobby, the servos' rotor unknown to the model",
     {"profile": "hobby", "model_armature": 0.0,
      "armature": PROFILES["hobby"]["model_armature"]}),
)  # fmt: skip
#: The "-model" loop puts the industrial profile's rotor inertia in the arm itself
#: (``model_armature``, ``--model-armature``): in the plant, and in the controllers' model and
#: default gains. The hobby profile declares its servos' there already; "-unknown" moves it to
#: the plant alone.
LOOP_KEYS = tuple(k for k, _, _ in LOOPS)
PROFILE_KEYS = ("ideal", "industrial", "hobby")
#: The loops each arm runs by default, cut so that the whole run takes about 40 minutes of
#: 2 cores: every condition on the paper arm and SO-101; on UR5 and Panda all but the velocity
#: sensor, the slew limit and the envelope; and the profiles, with their rotor inertia in the
#: model too where a target is checked.
_CONDITIONS = tuple(k for k in LOOP_KEYS if not k.startswith(PROFILE_KEYS))
_BIG = tuple(k for k in _CONDITIONS if k not in ("vsensor", "slew", "envelope"))
DEFAULT_LOOPS = {
    "paper_2dof": ("ideal", *_CONDITIONS, "industrial", "industrial-model", "hobby"),
    "so101": ("ideal", *_CONDITIONS, "industrial", "hobby", "hobby-unknown"),
    "ur5": ("ideal", *_BIG, "industrial", "industrial-model", "hobby"),
    "panda": ("ideal", *_BIG, "industrial", "industrial-model", "hobby"),
    "kinova": ("ideal", "industrial", "industrial-model", "hobby"),
    "desktop_servo": ("ideal", "industrial", "hobby", "hobby-unknown"),
}
#: The controllers each arm runs by default (every one where not listed).
DEFAULT_ROWS = {"kinova": ("PD", "RBFNN-O"), "desktop_servo": ("PD", "RBFNN-O")}
ARMS = tuple(DEFAULT_LOOPS)
#: The long runs: these arms, the learning controllers, under this loop.
LONG_ARMS = ("paper_2dof", "ur5")
LONG_LOOP = "noise"
#: Targets: (profile, arms, largest MATE in rad or None, least PD / RBFNN-O).
TARGETS = (
    ("industrial", ("ur5", "panda", "kinova", "paper_2dof"), 1e-3, 20.0),
    ("hobby", ("so101", "desktop_servo"), None, 10.0),
)
MARK = "<!-- tables -->"


def source(arm: str) -> str:
    """What ``ExperimentConfig.robot`` takes for an arm of the tables."""
    return ARM_SOURCES.get(arm, arm)


def feasible(arm: str, controller: str) -> bool:
    """Whether a controller is run on an arm (RBFNN-L only where its lattice fits)."""
    if controller != "rbfnn-l":
        return True
    return lattice_size(3, 3 * build_robot(ExperimentConfig(robot=source(arm))).nv) <= LATTICE_CAP


def loop_settings(key: str, robot, trajectory, dt: float) -> dict[str, Any]:
    """The loop settings of ``LOOPS[key]`` for an arm and its reference.

    ``"slew"`` lets each joint's torque rise from zero to its effort limit in
    :data:`SLEW_TIME` (``slew = effort / 0.01 s``, N m/s), the rate of a current loop that
    reaches full torque in 10 ms. ``"envelope"`` puts each motor's no-load speed at
    :data:`SPEED_FACTOR` times the reference's peak speed on its joint (sampled at the control
    rate over one period), with the URDF's effort limits as the torque at rest: at the peak
    speed, half the effort limit is left to drive the motion.
    """
    settings = dict(next(s for k, _, s in LOOPS if k == key))
    if key == "slew":
        settings["slew"] = (robot.effort_limit / SLEW_TIME).tolist()
    elif key == "envelope":
        t = np.arange(0.0, trajectory.period, dt)
        peak = np.abs(trajectory.evaluate(t)[1]).max(axis=0)
        settings["no_load_speed"] = (SPEED_FACTOR * peak).tolist()
    return settings


def cli_options(settings: dict[str, Any]) -> str:
    """The ``rbfnn run`` options of loop settings, e.g. ``--encoder-counts 131072``."""
    parts = []
    for k, v in settings.items():
        if isinstance(v, list):
            v = ",".join(f"{x:.4g}" for x in v)
        parts.append(f"--{k.replace('_', '-')} {v}")
    return " ".join(parts)


def learned_size(controller, state: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The largest learned value of each snapshot of a run (``Result.extras``), by name:
    ``"max|W|"`` (RBFNN's weights, N m), ``"max|theta|"`` and ``"max|theta - theta0|"``
    (Slotine-Li's parameters, in their own units), ``"max table RMS"`` (ILC, N m)."""
    if "weights" in state:
        return {"max|W|": np.abs(state["weights"]).max(axis=(1, 2))}
    if "theta" in state:
        th = state["theta"]
        return {
            "max|theta|": np.abs(th).max(axis=1),
            "max|theta - theta0|": np.abs(th - controller.theta0_).max(axis=1),
        }
    if "table_rms" in state:
        return {"max table RMS": state["table_rms"].max(axis=1)}
    return {}


def run_group(arm: str, loop: str, rows: list[tuple[str, str, dict]], duration: float,
              long: bool, progress) -> list[dict]:  # fmt: skip
    """The controllers ``rows`` on one arm and loop, stepped together (in a worker process).

    A run that diverges is a result; a failure is recorded with its message, not raised, so
    that the other groups' results are kept."""
    import warnings

    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    t0, c0 = time.perf_counter(), time.process_time()
    base = {"arm": arm, "loop": loop, "duration": duration}
    try:
        runs = _run_group(arm, loop, rows, duration, long, progress)
    except Exception as exc:  # any failure: recorded with its message
        message = f"{type(exc).__name__}: {exc}"
        runs = [{"row": row, "controller": name, "status": "error", "message": message,
                 "MATE": []} for row, name, _ in rows]  # fmt: skip
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return [{**base, **r, "group_wall_s": wall, "group_cpu_s": cpu} for r in runs]


def _run_group(arm, loop, rows, duration, long, progress) -> list[dict]:
    first = ExperimentConfig(robot=source(arm), duration=duration)
    robot = build_robot(first)
    traj = build_trajectory(first, robot)
    settings = loop_settings(loop, robot, traj, first.control_dt)
    first = first.replace(**settings)
    # The rotor inertia a profile or a loop puts in the arm, and the arm's reference.
    robot = build_robot(first)
    traj = build_trajectory(first, robot)
    exps = []
    for _, name, params in rows:
        cfg = first.replace(controller=name, params=dict(params))
        exps.append(build(cfg, robot=robot, trajectory=traj))
    if len(exps) == 1:  # one run: simulate's records, half a batch's peak memory
        results = [exps[0].run(progress=progress, on_divergence="return")]
    else:
        for e in exps:  # as simulate sets them up: for the loop's lag
            e.controller.setup(robot, traj, first.control_dt, lag=loop_lag(e.sensing, e.actuation),
                               friction=e.plant.dry_friction)  # fmt: skip
        results = rbfnn.simulate_batch(
            robot,
            [e.controller for e in exps],
            [traj] * len(exps),
            duration,
            control_dt=first.control_dt,
            plants=[e.plant for e in exps],
            sensing=[e.sensing for e in exps],
            actuation=[e.actuation for e in exps],
            setup=False,
            progress=progress,
            on_divergence="return",
        )
    out = []
    for (row, name, _), exp, res in zip(rows, exps, results, strict=True):
        final = exp.metrics(res)["MATE"] if len(res) else [float("nan")] * robot.nv
        by = mate_by_period(res.t, res.e, traj.period)
        rec = {
            "row": row,
            "controller": name,
            "status": res.status,
            "message": res.message,
            "t_end": float(res.t[-1]) if len(res) else 0.0,
            "nv": robot.nv,
            "period_s": traj.period,
            "settings": settings,
            "params": exp.config.params,
            "MATE": final,
            "mate_by_period": [max(m) for m in by],
            "trend": trend(by).state,
            "shaped_share": shaped_share(res),
            # What the learning guard did (rbfnn.controllers.guard), for a learning controller.
            "guard": [
                {"t": ev["t"], "joint": ev["joint"], "action": ev["action"]}
                for ev in (res.meta.get("guard") or {}).get("events", [])
            ],
        }
        if long and res.extras:
            rec["t_state"] = res.extras["t_state"].tolist()
            rec["learned"] = {
                k: v.tolist() for k, v in learned_size(exp.controller, res.extras).items()
            }
        out.append(rec)
    return out


def shaped_share(res) -> float | None:
    """The share of ticks at which the plant received another torque than the command (a delay,
    the slew limit or the envelope binding on some joint); None without such a link."""
    if res.tau_applied is None or not len(res):
        return None
    tau = res.tau
    off = np.abs(res.tau_applied - tau) > 1e-9 * (1.0 + np.abs(tau))
    return float(off.any(axis=1).mean())


def fmt(x: float | None, digits: int = 2) -> str:
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.{digits}e}"


def worst(r: dict | None) -> float | None:
    """The worst joint's MATE of a finished run, or None."""
    if r is None or r["status"] != "success" or not r["MATE"]:
        return None
    return max(r["MATE"])


def cell(r: dict | None, ideal: dict | None) -> str:
    """A table cell: MATE and its ratio to the ideal loop's."""
    if r is None:
        return "-"
    if r["status"] == "diverged":
        return f"diverged at {r['t_end']:.0f} s"
    if r["status"] != "success":
        return r["status"]
    m, m0 = worst(r), worst(ideal)
    if ideal is r or m0 is None:
        return fmt(m)
    return f"{fmt(m)} ({fmt_ratio(m / m0)})"


def fmt_ratio(x: float) -> str:
    """A ratio to the ideal loop: ``1.03x``, ``35.3x``, ``2040x``."""
    return f"{x:.3g}x" if x < 1000 else f"{x:.0f}x"


def tables(runs: list[dict], settings: dict) -> str:
    """The Markdown tables of the results."""
    short = [r for r in runs if r["duration"] == settings["duration"]]
    by = {(r["arm"], r["loop"], r["row"]): r for r in short}
    labels = {k: label for k, label, _ in LOOPS}
    lines = [
        f"Defaults of `rbfnn run`, {settings['rate']:g} Hz, {settings['duration']:g} s per run; "
        "MATE of the worst joint over the last period (rad, of the true state), and in brackets "
        "its ratio to the same controller's on the ideal loop. "
        f"{len(short)} such runs; all the runs of this page took {settings['wall_s'] / 60:.0f} "
        f"min on {settings['jobs']} worker processes.",
        "",
    ]
    for arm in settings["arms"]:
        loops = [k for k in LOOP_KEYS if any(r[0] == arm and r[1] == k for r in by)]
        rows = [row for row, _, _ in CONTROLLERS if any(
            key[0] == arm and key[2] == row for key in by)]  # fmt: skip
        if not loops:
            continue
        nv = next(r["nv"] for r in short if r["arm"] == arm and "nv" in r)
        lines += [
            f"### {arm} ({nv} joints)",
            "",
            "| loop | " + " | ".join(rows) + " |",
            "|---|" + "---|" * len(rows),
        ]
        for k in loops:
            cells = [cell(by.get((arm, k, row)), by.get((arm, "ideal", row))) for row in rows]
            lines.append(f"| {labels[k]} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += rules_table(short, settings)
    lines += guard_table(short, labels)
    lines += targets_table(by, settings)
    lines += long_table([r for r in runs if r["duration"] != settings["duration"]], settings)
    return "\n".join(lines) + "\n"


def guard_table(runs: list[dict], labels: dict[str, str]) -> list[str]:
    """The runs in which the learning guard acted, and what it did (none: one line)."""
    acted = [r for r in runs if r.get("guard")]
    if not acted:
        return ["The learning guard acted in none of these runs.", ""]
    lines = [
        "### Where the learning guard acted",
        "",
        "| arm | loop | controller | actions (s: joint, action) |",
        "|---|---|---|---|",
    ]
    for r in acted:
        what = "; ".join(f"{ev['t']:.1f}: {ev['joint']}, {ev['action']}" for ev in r["guard"])
        lines.append(f"| {r['arm']} | {labels[r['loop']]} | {r['row']} | {what} |")
    quiet = len(runs) - len(acted)
    return lines + ["", f"In the other {quiet} runs it did not act.", ""]


def rules_table(runs: list[dict], settings: dict) -> list[str]:
    """The values the two rules give on each arm."""
    lines = [
        "### The rules' values",
        "",
        f"Slew: each joint's effort limit in {SLEW_TIME * 1e3:g} ms. No-load speed: "
        f"{SPEED_FACTOR:g} times the reference's peak speed on the joint.",
        "",
        "With each, the share of ticks at which it changed the torque the plant received (on "
        "some joint), the largest of any controller's run.",
        "",
        "| arm | slew (N m/s) | ticks it binds | no-load speed (rad/s) | ticks it binds |",
        "|---|---|---|---|---|",
    ]
    for arm in settings["arms"]:
        got = []
        for key, name in (("slew", "slew"), ("envelope", "no_load_speed")):
            rs = [r for r in runs if r["arm"] == arm and r["loop"] == key]
            if not rs:
                got += ["-", "-"]
                continue
            shares = [r["shaped_share"] for r in rs if r.get("shaped_share") is not None]
            got += [", ".join(f"{x:.3g}" for x in rs[0]["settings"][name]),
                    f"{100 * max(shares):.2g} %" if shares else "-"]  # fmt: skip
        if any(g != "-" for g in got):
            lines.append(f"| {arm} | " + " | ".join(got) + " |")
    return lines + [""] if len(lines) > 8 else []


def targets_table(by: dict, settings: dict) -> list[str]:
    """Each target of the page, checked."""
    labels = {k: label for k, label, _ in LOOPS}
    lines = [
        "### Targets",
        "",
        "| loop | arm | RBFNN-O MATE (rad) | PD MATE (rad) | PD / RBFNN-O | target | met |",
        "|---|---|---|---|---|---|---|",
    ]
    for profile, arms, cap, factor in TARGETS:
        goal = (f"<= {cap:g} rad and " if cap else "") + f"PD / RBFNN-O >= {factor:g}"
        loops = [k for k in LOOP_KEYS if k.startswith(profile)]
        for loop in loops:
            for arm in arms:
                o, p = worst(by.get((arm, loop, "RBFNN-O"))), worst(by.get((arm, loop, "PD")))
                if (arm, loop, "PD") not in by:
                    continue
                row = f"| {labels[loop]} | {arm} | {fmt(o)} | {fmt(p)} |"
                if o is None or p is None:
                    lines.append(f"{row} - | {goal} | - |")
                    continue
                met = p / o >= factor and (cap is None or o <= cap)
                lines.append(f"{row} {p / o:.3g} | {goal} | {'yes' if met else 'no'} |")
    return lines + [""]


def window_max(t: np.ndarray, x: np.ndarray, lo: float, hi: float) -> float:
    sel = (t >= lo) & (t <= hi)
    return float(x[sel].max()) if sel.any() else float("nan")


def long_summary(r: dict) -> list[dict]:
    """The figures of a long run: per learned quantity, its largest value at half the run and
    over its last 10 %, and the worst joint's MATE at half the run, at its best and at the end."""
    d = r["duration"]
    t = np.asarray(r.get("t_state", []), dtype=float)
    mates = np.asarray(r["mate_by_period"], dtype=float)
    if r["status"] != "success" or not len(t) or not len(mates):
        return []
    T = r["period_s"]
    start = np.arange(len(mates)) * T  # each full period's start, s
    before = mates[(start >= 0.4 * d) & (start + T <= 0.5 * d + 1e-9)]  # the 10 % up to d / 2
    last = mates[start >= 0.9 * d]
    out = []
    for name, series in r["learned"].items():
        x = np.asarray(series, dtype=float)
        mid = float(x[np.argmin(np.abs(t - 0.5 * d))])
        late = window_max(t, x, 0.9 * d, d)
        out.append({"quantity": name, "mid": mid, "late": late, "ratio": late / mid,
                    "mate_before": float(before.mean()) if len(before) else float("nan"),
                    "mate_late": float(last.mean()) if len(last) else float("nan"),
                    "mate_best": float(mates.min()), "mate_last": float(mates[-1])})  # fmt: skip
    return out


def long_table(runs: list[dict], settings: dict) -> list[str]:
    """The long runs: how large what each learner learned grows, and its MATE."""
    if not runs:
        return []
    d = settings["long_duration"]
    labels = {k: label for k, label, _ in LOOPS}
    a, b, c = 0.4 * d, 0.5 * d, 0.9 * d
    lines = [
        f"### {d:g} s under {labels[LONG_LOOP]}",
        "",
        f"The largest learned value at {b:g} s and its largest over the last {d - c:g} s; the "
        f"worst joint's MATE period by period, as a mean over the periods of {a:g} to {b:g} s "
        f"and of the last {d - c:g} s, its best period and its last; and `rbfnn run`'s trend "
        "verdict.",
        "",
        f"| arm | controller | learned value | at {b:g} s | max over last {d - c:g} s | ratio "
        f"| mean MATE, {a:g}-{b:g} s | mean MATE, last {d - c:g} s | best MATE | last MATE "
        "| trend |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        if r["status"] != "success":
            lines.append(f"| {r['arm']} | {r['row']} | {cell(r, None)} |" + " - |" * 8)
            continue
        for s in long_summary(r):
            lines.append(
                f"| {r['arm']} | {r['row']} | {s['quantity']} | {s['mid']:.4g} | "
                f"{s['late']:.4g} | {s['ratio']:.3f} | {fmt(s['mate_before'])} | "
                f"{fmt(s['mate_late'])} | {fmt(s['mate_best'])} | {fmt(s['mate_last'])} | "
                f"{r['trend']} |"
            )
    return lines + [""]


def figure(runs: list[dict], path: Path) -> Path:
    """The largest learned value over time (over its value at half the run) and the worst
    joint's MATE period by period, of each long run."""
    from rbfnn.plots import pyplot, save_figure

    plt = pyplot()
    arms = list(dict.fromkeys(r["arm"] for r in runs))
    fig, axes = plt.subplots(2, len(arms), figsize=(4.6 * len(arms), 6.2), squeeze=False)
    colors = {"RBFNN-O": "tab:blue", "RBFNN-L": "tab:orange", "Slotine-Li": "tab:green",
              "ILC": "tab:red"}  # fmt: skip
    for j, arm in enumerate(arms):
        top, bottom = axes[0, j], axes[1, j]
        for r in (r for r in runs if r["arm"] == arm and r.get("learned")):
            t = np.asarray(r["t_state"])
            name = next(iter(r["learned"])) if r["row"] != "Slotine-Li" else "max|theta - theta0|"
            x = np.asarray(r["learned"][name])
            mid = x[np.argmin(np.abs(t - 0.5 * r["duration"]))]
            if not mid > 0:  # nothing learned yet at half the run (a run of a few ticks)
                continue
            color = colors.get(r["row"], "k")
            gone = f" (diverged at {r['t_end']:.0f} s)" if r["status"] == "diverged" else ""
            top.plot(t, x / mid, color=color, label=f"{r['row']}: {name}{gone}")
            worst_by = np.asarray(r["mate_by_period"])
            tp = (np.arange(len(worst_by)) + 1) * r["period_s"]
            bottom.semilogy(tp, worst_by, color=color, label=r["row"])
        top.set_title(f"{arm}: largest learned value")
        top.set_ylabel("over its value at half the run")
        bottom.set_ylabel("MATE per period, worst joint (rad)")
        bottom.set_xlabel("t (s)")
        for ax in (top, bottom):
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def plan(arms: list[str], loops: list[str] | None, rows_given: list[str] | None,
         duration: float, long_duration: float,
         long_arms: list[str]) -> list[tuple[float, Any]]:  # fmt: skip
    """The groups to run, longest first (for the workers' balance): (simulated s, task)."""
    groups = []
    if long_duration > 0:
        for arm in long_arms:
            rows = [c for c in CONTROLLERS if c[0] in LEARNERS and feasible(arm, c[1])
                    and (rows_given is None or c[0] in rows_given)]  # fmt: skip
            # The long runs one by one: a batch of them would hold twice their records at once.
            for row in rows:
                task = functools.partial(run_group, arm, LONG_LOOP, [row], long_duration, True)
                groups.append((long_duration, task))
    for arm in arms:
        wanted = DEFAULT_ROWS.get(arm) if rows_given is None else rows_given
        rows = [c for c in CONTROLLERS if (wanted is None or c[0] in wanted)
                and feasible(arm, c[1])]  # fmt: skip
        for loop in loops or DEFAULT_LOOPS.get(arm, PROFILE_KEYS):
            task = functools.partial(run_group, arm, loop, rows, duration, False)
            groups.append((duration * len(rows), task))
    return groups


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-robustness", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per run")
    p.add_argument("--arms", type=name_list, default=",".join(ARMS), help="comma-separated arms")
    p.add_argument(
        "--loops",
        type=name_list,
        default=None,
        help=f"comma-separated loops for every arm, of {', '.join(LOOP_KEYS)} (default: each "
        "arm's own list, see DEFAULT_LOOPS)",
    )
    p.add_argument(
        "--rows",
        type=name_list,
        default=None,
        help="comma-separated controllers for every arm, of "
        f"{', '.join(c[0] for c in CONTROLLERS)} (default: each arm's own list, see "
        "DEFAULT_ROWS)",
    )
    p.add_argument("--long-duration", type=float, default=2000.0,
                   help="simulated s of the long runs (0: none)")  # fmt: skip
    p.add_argument("--long-arms", type=name_list, default=",".join(LONG_ARMS),
                   help="comma-separated arms of the long runs")  # fmt: skip
    add_page_options(p, figure=True, from_json=True)
    args = p.parse_args(argv)
    bad = sorted(set(args.loops or ()) - set(LOOP_KEYS))
    if bad:
        p.error(f"unknown loop(s) {', '.join(bad)}; known: {', '.join(LOOP_KEYS)}")
    bad = sorted(set(args.rows or ()) - {c[0] for c in CONTROLLERS})
    if bad:
        p.error(f"unknown controller(s) {', '.join(bad)}; known: "
                f"{', '.join(c[0] for c in CONTROLLERS)}")  # fmt: skip
    out = Path(args.out)
    if args.from_json:
        import json

        doc = json.loads(Path(args.from_json).read_text())
        return report(doc["runs"], doc["settings"], args.doc, args.figure)
    jobs = args.jobs or min(2, default_jobs())
    groups = plan(args.arms, args.loops, args.rows, args.duration, args.long_duration,
                  args.long_arms)  # fmt: skip
    groups.sort(key=lambda g: -g[0])
    total = sum(g[1].args[3] for g in groups)  # the bar counts each group's simulated s once
    t0 = time.perf_counter()
    done = run_tasks([g[1] for g in groups], jobs, total=total, label="robustness")
    wall = time.perf_counter() - t0
    runs = [r for group in done for r in group]
    order = {(a, k): i for i, (a, k) in enumerate((a, k) for a in args.arms for k in LOOP_KEYS)}
    runs.sort(key=lambda r: (r["duration"] != args.duration, order.get((r["arm"], r["loop"]), 0),
                             [c[0] for c in CONTROLLERS].index(r["row"])))  # fmt: skip
    settings = {"arms": args.arms, "duration": args.duration, "rate": 1000.0, "jobs": jobs,
                "long_duration": args.long_duration, "wall_s": wall,
                "cpu_s": sum(g[0]["group_cpu_s"] for g in done if g),
                "rbfnn": rbfnn.__version__}  # fmt: skip
    write_json(out / "results.json", jsonable({"settings": settings, "runs": runs}))
    return report(runs, settings, args.doc, args.figure, out)


def report(runs: list[dict], settings: dict, doc: str | None, fig: str | None,
           out: Path | None = None) -> int:  # fmt: skip
    """Write the tables (to ``out/results.md`` and the page ``doc``) and the figure, print the
    tables and what did not finish; exit code 1 if a run failed with an error (a run that
    diverged is a result)."""
    text = tables(runs, settings)
    if out is not None:
        write_text(out / "results.md", text)
    if doc:
        rewrite_tables(Path(doc), text, MARK)
    long = [r for r in runs if r["duration"] != settings["duration"]]
    if fig and long:
        figure(long, Path(fig))
    print(text)
    print(
        f"{len(runs)} runs on {settings['jobs']} worker(s) in {settings['wall_s']:.0f} s "
        f"({settings['cpu_s']:.0f} s of CPU)."
    )
    for r in runs:  # every run that did not finish, with its message
        if r["status"] != "success":
            where = f"{r['arm']} / {r['loop']} / {r['row']}"
            print(f"{where}: {r['status']} {r.get('message', '')}", file=sys.stderr)
    return int(any(r["status"] == "error" for r in runs))


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RbfnnError as exc:  # bad input: one line
        sys.exit(f"robustness: error: {exc}")
