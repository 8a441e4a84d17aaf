"""Learning on every arm by rule: the tables of docs/arms.md ("Learning on every arm").

    python benchmarks/learning.py [--out rbfnn-learning] [--duration 300] [--jobs 2]
                                  [--arms all|a,b,...] [--chains 2,3,...] [--seeds 0,1,2]
                                  [--chain-duration 600] [--doc docs/arms.md]
                                  [--m-arms ur5,kinova] [--ms 40,80,160,240]

Every run is ``rbfnn run``'s defaults at 1 kHz (one ``rbfnn.experiment`` configuration):
RBFNN-O with ``m="auto"`` and PD with the same gains, for ``--duration`` s, on every arm that
``rbfnn robots`` lists and on the URDFs of ``benchmarks/urdf`` (a light desktop arm of
hobby servos, a heavy industrial arm, a SCARA with a prismatic quill, mixed joint axes). For
each arm: the
node count and width chosen, the learning rate, ``K1``, the floor the capacity check predicts
(:func:`rbfnn.capacity.capacity` after 300 s of learning), the MATE measured over the last
period, PD's over RBFNN-O's, the periods to come within twice the final MATE, the verdict of
:func:`rbfnn.metrics.trend` and the last period over the best (a drift shows above 1.2).

With ``--chains``, generated chains of those sizes and ``--seeds`` run ``--chain-duration`` s;
the table gives MATE after 300 s and at the end, with the predicted floor beside them.

With ``--m-arms``, RBFNN-O runs on those arms at each node count of ``--ms``, once with the
default learning rate (:func:`rbfnn.defaults.default_rate`, which keeps each node's rate
whatever ``m``) and once at the constant ``rho = 2`` 1/s: the periods to come within twice the
final MATE, and the final MATE, side by side.

The controller's time per call (p50 and p99, us, the medians over 11 bursts of 2000 calls) is
measured on Panda at the node count chosen and at the cost cap
(:data:`rbfnn.defaults.AUTO_BUDGET`), with Pinocchio's ABA timed beside it.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

import numpy as np

from rbfnn.bench.pages import rewrite_tables
from rbfnn.commands.args import name_list
from rbfnn.experiment import ExperimentConfig, build
from rbfnn.io import jsonable, write_json, write_text
from rbfnn.metrics import settled_period
from rbfnn.parallel import default_jobs, run_tasks

MARK = "<!-- learning -->"
#: Arms written outside the registry, of the kinds a user brings (``benchmarks/urdf``).
USER_ARMS = [str(p) for p in sorted((Path(__file__).parent / "urdf").glob("*.urdf"))]


def run(cfg: dict, progress) -> dict:
    """One run (in a worker): its figures."""
    import warnings

    warnings.simplefilter("ignore")  # missing meshes: irrelevant here
    exp = build(ExperimentConfig.from_dict(cfg))
    t0 = time.perf_counter()
    res = exp.run(progress=progress, on_divergence="return")
    wall = time.perf_counter() - t0
    doc = exp.metrics_doc(res) if len(res) else {"MATE": [], "MATE_by_period": []}
    c = exp.controller
    out = {
        "config": cfg,
        "status": res.status,
        "wall_s": wall,
        "MATE": doc["MATE"],
        "mate_by_period": doc["MATE_by_period"],
        "trend": doc.get("trend", {}),
        "period": exp.trajectory.period,
        "K1": np.asarray(c.K1_, dtype=float).tolist(),
    }
    if hasattr(c, "rbf_"):
        out.update(
            m=int(c.rbf_.m),
            sigma=float(c.sigma_),
            rate=(c.gamma_ / c.K2_).tolist(),
            floor=c.capacity_.floor.tolist() if hasattr(c, "capacity_") else None,
        )
    return out


def call_times(
    robot: str, m: int | None, calls: int = 2000, bursts: int = 11
) -> dict[str, tuple[float, float]]:
    """p50 and p99 of one RBFNN-O call ``ctrl(t, q, v, q_d, v_d, a_d)`` on ``robot``, us, and of
    Pinocchio's ABA at the same state timed beside it: the medians over ``bursts`` bursts of
    ``calls`` calls each (a burst that the shared machine interrupts moves one sample)."""
    params = {} if m is None else {"m": m, "n_init": 1}
    exp = build(ExperimentConfig(robot=robot, controller="rbfnn-o", duration=1.0, params=params))
    c, r = exp.controller, exp.robot
    c.setup(r, exp.trajectory, exp.config.control_dt)
    c.reset()
    t = np.arange(calls + 200) * exp.config.control_dt
    q, v, a = exp.trajectory.evaluate(t)
    qc = r.configuration(q)
    tau = np.zeros(r.nv)
    stats: dict[str, list] = {"controller": [], "aba": []}
    for _ in range(bursts):
        own, aba = np.empty(len(t)), np.empty(len(t))
        for k in range(len(t)):
            t0 = time.perf_counter_ns()
            c(t[k], qc[k], v[k], q[k], v[k], a[k])
            t1 = time.perf_counter_ns()
            r.aba(qc[k], v[k], tau)
            own[k], aba[k] = t1 - t0, time.perf_counter_ns() - t1
        for name, d in (("controller", own), ("aba", aba)):
            stats[name].append(np.percentile(d[200:] / 1e3, [50, 99]))
    return {k: tuple(float(x) for x in np.median(v, axis=0)) for k, v in stats.items()}


def reach(d: dict) -> int | None:
    """The first period whose worst joint is within twice the final worst joint."""
    return settled_period(d["mate_by_period"])


def settling(o: dict) -> str:
    """The trend's cells of a row: the verdict, and the last period over the best."""
    worst = [max(x) for x in o["mate_by_period"]]
    return f"{o['trend'].get('state', '-')} | {worst[-1] / min(worst):.2f}"


def at(d: dict, seconds: float) -> float:
    """The worst joint's MATE over the last full period before ``seconds``."""
    by = d["mate_by_period"]
    j = min(len(by), int(np.floor(seconds / d["period"] + 1e-9))) - 1
    return max(by[j]) if j >= 0 else float("nan")


def gains(k1: list[float]) -> str:
    """``K1`` of a row: one value, or its range where the stiffness rule raised some joints."""
    lo, hi = min(k1), max(k1)
    return f"{lo:.3g}" if hi <= lo * (1 + 1e-6) else f"{lo:.3g} to {hi:.3g}"


def table(header: str, rows: list[str]) -> str:
    """A Markdown table: the ``header`` line, its rule and the ``rows``."""
    return "\n".join([header, "|" + "---|" * (header.count("|") - 1), *rows])


def arm_table(r: dict) -> str:
    lines = []
    for arm, d in r.items():
        o, p = d["rbfnn-o"], d["pd"]
        if not o["MATE"] or not p["MATE"]:
            lines.append(f"| {Path(arm).stem} | {o['status']} / {p['status']} |" + " |" * 11)
            continue
        lines.append(
            f"| {Path(arm).stem} | {len(o['MATE'])} | {o['m']} | {o['sigma']:.3g} "
            f"| {min(o['rate']):.3g} "
            f"| {gains(o['K1'])} | {max(o['floor']):.2e} | {max(o['MATE']):.2e} "
            f"| {max(p['MATE']):.2e} | {max(p['MATE']) / max(o['MATE']):.0f} | {reach(o)} "
            f"| {settling(o)} |"
        )
    return table(
        "| arm | nv | m | sigma | Gamma / K2 (1/s) | K1 (1/s) | predicted floor | RBFNN-O MATE "
        "| PD MATE | PD / RBFNN-O | periods to 2x final | trend | last / best |",
        lines,
    )


def chain_table(r: dict, chain_s: float) -> str:
    lines = []
    for (n, seed), d in r.items():
        o, p = d["rbfnn-o"], d["pd"]
        if not o["MATE"]:
            lines.append(f"| {n} | {seed} | {o['status']} |" + " |" * 7)
            continue
        lines.append(
            f"| {n} | {seed} | {o['m']} | {gains(o['K1'])} | {max(o['floor']):.2e} "
            f"| {at(o, 300.0):.2e} | {max(o['MATE']):.2e} | {max(p['MATE']):.2e} "
            f"| {settling(o)} |"
        )
    return table(
        f"| chain | seed | m | K1 (1/s) | predicted floor | MATE after 300 s | MATE after "
        f"{chain_s:.0f} s | PD MATE | trend | last / best |",
        lines,
    )


def m_table(r: dict) -> str:
    lines = []
    for (arm, m), d in r.items():
        o, c = d["rule"], d["constant"]
        if not o["MATE"] or not c["MATE"]:
            lines.append(f"| {arm} | {m} | {o['status']} / {c['status']} |" + " |" * 4)
            continue
        lines.append(
            f"| {arm} | {m} | {min(o['rate']):.3g} | {reach(o)} | {max(o['MATE']):.2e} "
            f"| {reach(c)} | {max(c['MATE']):.2e} |"
        )
    return table(
        "| arm | m | default rho (1/s) | periods to 2x final | MATE | periods at rho = 2 "
        "| MATE at rho = 2 |",
        lines,
    )


def main(argv: list[str] | None = None) -> int:
    from rbfnn.robots.registry import available

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="rbfnn-learning", help="output folder")
    p.add_argument("--duration", type=float, default=300.0, help="simulated s per arm")
    p.add_argument("--arms", type=name_list, default=None, help="arms (default: every one)")
    p.add_argument("--chains", type=name_list, default=[], help="chain sizes, e.g. 2,3,4")
    p.add_argument("--seeds", type=name_list, default=["0"], help="chain seeds")
    p.add_argument("--chain-duration", type=float, default=600.0, help="simulated s per chain")
    p.add_argument("--m-arms", type=name_list, default=["ur5", "kinova"],
                   help="arms of the node-count table (empty: none)")  # fmt: skip
    p.add_argument("--ms", type=name_list, default=["40", "80", "160", "240"],
                   help="node counts of that table")  # fmt: skip
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: 2)")
    p.add_argument("--doc", default=None, help="a page whose tables to rewrite")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = args.jobs or min(2, default_jobs())
    arms = list(args.arms or [a for a in sorted(available()) if "<" not in a] + USER_ARMS)
    chains = [(int(n), int(s)) for n in args.chains for s in args.seeds]

    def cfg(robot, controller, duration, params=None) -> dict:
        return ExperimentConfig(
            robot=robot, controller=controller, duration=duration, params=params or {}
        ).to_dict()

    keys = [("arm", a, c) for a in arms for c in ("rbfnn-o", "pd")]
    keys += [("chain", ns, c) for ns in chains for c in ("rbfnn-o", "pd")]
    sized = [(a, int(m)) for a in (args.m_arms or []) if a for m in args.ms]
    cfgs_m = [
        cfg(a, "rbfnn-o", args.duration, {"m": m, **({"gamma_rate": 2.0} if k else {})})
        for a, m in sized
        for k in (0, 1)
    ]
    cfgs = [
        cfg(k[1], k[2], args.duration)
        if k[0] == "arm"
        else cfg(f"chain{k[1][0]}:{k[1][1]}" if k[1][1] else f"chain{k[1][0]}", k[2],
                 args.chain_duration if k[2] == "rbfnn-o" else args.duration)
        for k in keys
    ]  # fmt: skip
    keys += [("m", am, kind) for am in sized for kind in ("rule", "constant")]
    cfgs += cfgs_m
    t0 = time.perf_counter()
    done = run_tasks(
        [functools.partial(run, c) for c in cfgs],
        jobs,
        total=sum(c["duration"] for c in cfgs),
        label="learning",
    )
    r: dict = {"arm": {}, "chain": {}, "m": {}}
    for (group, name, ctrl), doc in zip(keys, done, strict=True):
        r[group].setdefault(name, {})[ctrl] = doc
    wall = time.perf_counter() - t0
    text = ""
    if r["arm"]:
        text += arm_table(r["arm"]) + "\n"
    if r["chain"]:
        text += "\n" + chain_table(r["chain"], args.chain_duration) + "\n"
    if r["m"]:
        text += "\n" + m_table(r["m"]) + "\n"
    panda = r["arm"].get("panda", {}).get("rbfnn-o")
    if panda:
        from rbfnn.defaults import AUTO_BUDGET

        cap = AUTO_BUDGET // 21
        chosen, capped = call_times("panda", panda["m"]), call_times("panda", cap)
        text += (
            "\nRBFNN-O's call on Panda (p50 / p99, us, medians of 11 bursts of 2000 calls): "
            f"{chosen['controller'][0]:.1f} / {chosen['controller'][1]:.1f} at the m = "
            f"{panda['m']} chosen, {capped['controller'][0]:.1f} / {capped['controller'][1]:.1f} "
            f"at the cap m = {cap}; Pinocchio's ABA alone, timed beside it: "
            f"{chosen['aba'][0]:.1f} / {chosen['aba'][1]:.1f}.\n"
        )
        r["panda_call_us"] = {"chosen": chosen, "cap": capped}
    write_text(out / "results.md", text)
    write_json(out / "results.json", {"wall_s": wall, "runs": jsonable(
        {g: {str(k): v for k, v in d.items()} if isinstance(d, dict) else d
         for g, d in r.items()})})  # fmt: skip
    if args.doc:
        rewrite_tables(args.doc, text, MARK)
    print(text)
    print(f"{len(cfgs)} runs in {wall:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
