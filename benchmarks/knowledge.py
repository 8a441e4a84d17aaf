"""Reusing what RBFNN-O learned: the tables and the figure of docs/knowledge.md.

    python benchmarks/knowledge.py [--out rbfnn-knowledge] [--duration 300] [--jobs 2]
                                   [--doc docs/knowledge.md]

Every run has ``rbfnn run``'s defaults at 1 kHz unless said otherwise, and is one
``rbfnn.experiment`` configuration (the same as ``rbfnn run`` with the options given).

1. **Frozen.** On UR5, Panda and the paper arm, RBFNN-O learns for ``--duration`` s; its
   knowledge (``weights.npz``) then drives ``rbfnn-frozen`` for 20 s. Compared per joint: the
   frozen run's MATE over its second period against the learned run's last period and its
   second period.
2. **Warm starts.** From the UR5 knowledge of 1, RBFNN-O learns again from ``W_bar`` when the
   plant changes (a 1 kg payload; the payload and 0.5 N m s/rad of friction) and when the task
   changes (the same reference at 0.8 of its amplitude, whose ``Z_d`` lies near the stored
   nodes), against a start from zero: the periods each takes to come within twice its final
   MATE.
3. **A reference that never repeats.** UR5 tracks a held-out member of a quasi-periodic family
   (``--trajectory quasiperiodic``, member 0 of family 0) for ``--duration`` s: RBFNN-O and
   RBFNN-L with their nodes placed on ten other members (``family = 10``; m = 300 and
   ``gamma_rate = 8``: a torus in 18-D needs more nodes than an orbit, and learns faster),
   MBFF and PD. The error is given over time, in windows of five periods of the slowest
   component.

The figure: the worst joint's MATE period by period, learning from scratch, frozen and from a
warm start.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

import numpy as np

from rbfnn.bench.pages import add_page_options, rewrite_tables
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.metrics import mate_by_period, settled_period
from rbfnn.parallel import default_jobs, run_tasks

FROZEN_ARMS = ("ur5", "panda", "paper_2dof")
FROZEN_S = 20.0
PLANTS = (("+1 kg", {"payload": 1.0}), ("+1 kg, friction", {"payload": 1.0, "viscous": 0.5}))
#: The non-periodic task: nodes on this many other members, this many of them, and the
#: learning rate rule scaled by this (the default rule's rate is 2 1/s).
FAMILY, FAMILY_M, FAMILY_RATE = 10, 300, 8.0
#: The changed task: the same reference at this share of its excursion.
TASK, TASK_SCALE = "task: 0.8 of the amplitude", 0.8
MARK = "<!-- tables -->"


def run(cfg: dict, out: str, name: str, progress, scale: float | None = None) -> dict:
    """One run (in a worker): its per-joint metrics, its error by period and by window, and
    (for an RBFNN) its knowledge saved as ``out/<name>.npz``. With ``scale``, the reference is
    the configuration's own at ``scale`` times its excursion about its offset (the same task,
    smaller: the checked default of a smaller ``amplitude`` may centre elsewhere)."""
    import warnings

    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    config = ExperimentConfig.from_dict(cfg)
    exp = build(config)
    if scale is not None:
        exp = build(config, trajectory=exp.trajectory.scaled(scale), checked=True)
    t0 = time.perf_counter()
    res = exp.run(progress=progress, on_divergence="return")
    wall = time.perf_counter() - t0
    T = exp.step
    by = mate_by_period(res.t, res.e, T)
    doc = {
        "config": cfg,
        "status": res.status,
        "wall_s": wall,
        "step": T,
        "MATE": exp.metrics(res)["MATE"] if len(res) else [],
        "mate_by_step": by,
        "second": by[1] if len(by) > 1 else None,
    }
    if hasattr(exp.controller, "knowledge") and len(res):
        path = Path(out) / f"{name}.npz"
        doc["weights"] = str(exp.controller.knowledge(res, exp.metrics_doc(res)).save(path))
    return doc


def _name(key: tuple[str, str]) -> str:
    """A file name for a run's knowledge, one per run of the benchmark."""
    return "-".join("".join(ch if ch.isalnum() else "_" for ch in part) for part in key)


def reach(doc: dict) -> int | None:
    """The first period whose worst joint is within twice the final worst joint."""
    return settled_period(doc["mate_by_step"], max(doc["MATE"]))


def fmt(x: float) -> str:
    return f"{x:.2e}"


def tables(r: dict) -> str:
    lines = ["### Frozen: the learned network without learning", ""]
    lines += [
        "| arm | learned, last period | learned, 2nd period | frozen, 2nd period | frozen / "
        "learned last (worst joint) | frozen / learned 2nd (worst joint) |",
        "|---|---|---|---|---|---|",
    ]
    for arm in FROZEN_ARMS:
        learn, frozen = r["learn"][arm], r["frozen"][arm]
        a, b, c = np.array(learn["MATE"]), np.array(learn["second"]), np.array(frozen["second"])
        lines.append(
            f"| {arm} | {fmt(a.max())} | {fmt(b.max())} | {fmt(c.max())} | "
            f"{(c / a).max():.2f} | {(c / b).max():.3f} |"
        )
    lines += [
        "",
        "MATE of the worst joint (rad); the ratios are the largest over the joints.",
        "",
        "### Warm starts on UR5",
        "",
        "| change | from zero: 1st period | periods to 2x final | final MATE | warm: 1st period "
        "| periods to 2x final | final MATE |",
        "|---|---|---|---|---|---|---|",
    ]
    for label in r["warm"]:
        z, w = r["zero"][label], r["warm"][label]
        cells = [
            f"{fmt(max(d['mate_by_step'][0]))} | {reach(d)} | {fmt(max(d['MATE']))}" for d in (z, w)
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    q = r["quasi"]
    step = next(iter(q.values()))["step"]
    n = min(len(d["mate_by_step"]) for d in q.values())
    lines += [
        "",
        "### A held-out reference that never repeats (UR5)",
        "",
        f"MATE of the worst joint (rad) over each window of {step:.1f} s (five periods of the "
        "slowest component).",
        "",
        "| controller | "
        + " | ".join(f"{j * step:.0f}-{(j + 1) * step:.0f} s" for j in range(n))
        + " |",
        "|---|" + "---|" * n,
    ]
    for label, d in q.items():
        cells = [fmt(max(m)) for m in d["mate_by_step"][:n]]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(r: dict, path: Path) -> Path:
    from rbfnn.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 4.6))
    T = r["learn"]["ur5"]["step"]
    curves = [
        ("learning from scratch (UR5)", r["learn"]["ur5"], "tab:blue", "-"),
        ("frozen, from its weights.npz (UR5)", r["frozen_long"], "tab:green", "-"),
        ("from scratch, 1 kg payload", r["zero"]["+1 kg"], "tab:red", "--"),
        ("warm start, 1 kg payload", r["warm"]["+1 kg"], "tab:orange", "-"),
    ]
    for label, d, color, style in curves:
        worst = [max(m) for m in d["mate_by_step"]]
        ax.semilogy((np.arange(len(worst)) + 1) * T, worst, style, color=color, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("MATE over each period, worst joint (rad)")
    ax.set_title("Reusing what RBFNN-O learned")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-knowledge", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s of each learning")
    add_page_options(p, figure=True)
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = args.jobs or min(2, default_jobs())
    dur = args.duration

    def cfg(robot="ur5", controller="rbfnn-o", duration=dur, **kw) -> dict:
        return ExperimentConfig(robot=robot, controller=controller, duration=duration,
                                **kw).to_dict()  # fmt: skip

    net = {"m": FAMILY_M, "gamma_rate": FAMILY_RATE}
    quasi = {
        "RBFNN-O, family nodes": cfg(trajectory="quasiperiodic", family=FAMILY, params=net),
        "RBFNN-L, family lattice": cfg(controller="rbfnn-l", trajectory="quasiperiodic",
                                       family=FAMILY, params=net),
        "MBFF": cfg(controller="mbff", trajectory="quasiperiodic"),
        "PD": cfg(controller="pd", trajectory="quasiperiodic"),
    }  # fmt: skip
    changes = {**dict(PLANTS), TASK: {}}
    scales = {TASK: TASK_SCALE}
    first = {("learn", arm): cfg(robot=arm) for arm in FROZEN_ARMS}
    first.update({("zero", label): cfg(**extra) for label, extra in changes.items()})
    first.update({("quasi", label): c for label, c in quasi.items()})
    t0 = time.perf_counter()
    keys = list(first)
    tasks = [functools.partial(run, first[k], str(out), _name(k), scale=scales.get(k[1]))
             for k in keys]  # fmt: skip
    done = run_tasks(tasks, jobs, total=len(keys) * dur, label="knowledge 1/2")
    r: dict = {"learn": {}, "zero": {}, "quasi": {}, "frozen": {}, "warm": {}}
    for (group, name), doc in zip(keys, done, strict=True):
        r[group][name] = doc
    weights = {arm: r["learn"][arm]["weights"] for arm in FROZEN_ARMS}
    second = {
        ("frozen", arm): cfg(
            robot=arm,
            controller="rbfnn-frozen",
            duration=FROZEN_S,
            params={"start_from": weights[arm]},
        )
        for arm in FROZEN_ARMS
    }
    second[("frozen_long", "ur5")] = cfg(
        controller="rbfnn-frozen", duration=min(dur, 60.0), params={"start_from": weights["ur5"]}
    )
    second.update({("warm", label): cfg(params={"start_from": weights["ur5"]}, **extra)
                   for label, extra in changes.items()})  # fmt: skip
    keys = list(second)
    done = run_tasks(
        [
            functools.partial(run, second[k], str(out), _name(k), scale=scales.get(k[1]))
            for k in keys
        ],
        jobs,
        total=sum(second[k]["duration"] for k in keys),
        label="knowledge 2/2",
    )
    for (group, name), doc in zip(keys, done, strict=True):
        if group == "frozen_long":
            r["frozen_long"] = doc
        else:
            r[group][name] = doc
    wall = time.perf_counter() - t0
    text = tables(r)
    write_text(out / "results.md", text)
    write_json(out / "results.json", {"duration": dur, "wall_s": wall, "runs": jsonable(r)})
    if args.doc:
        rewrite_tables(args.doc, text, MARK)
    fig = figure(r, Path(args.figure) if args.figure else out / "knowledge.png")
    print(text)
    print(f"{sum(1 for _ in first) + len(second)} runs in {wall:.0f} s; figure {fig}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
