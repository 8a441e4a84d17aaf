"""The wall-clock loop's long versions: the figures of docs/hardware.md.

    python benchmarks/hardware.py --json hardware.json          # every part, ~10 min
    python benchmarks/hardware.py --parts loop --doc docs/hardware.md

Parts (``--parts``, comma-separated):

- ``bare``: the machine's own floor, ``benchmarks/bare_link.py --fifo`` (two bare Python
  processes exchanging a packet every millisecond, no rbfnn in them) for 20 s, before the
  ``loop`` part and again after it: the share of ticks this machine answers in time on the
  day, beside rbfnn's;
- ``loop``: ``rbfnn control --robot ur5 --controller rbfnn-o --duration 120`` with the arm
  spawned, beside ``rbfnn run --command-delay 1`` for the same 120 s (the link's one tick);
  then both again under ``--profile industrial`` (whose one-tick command delay is the link's
  tick). Reported: the share of ticks answered in time, the round trip's p50 and p99.9, the
  ticks whose state the simulated arm itself sent more than half a period late (and the
  misses among them), and the last period's MATE of each and their ratio;
- ``crash``: ``rbfnn arm`` and ``rbfnn control`` started here; the controller killed with
  SIGKILL once the arm's clock passes 60 s. Reported: when the arm braked, how long until every
  joint was below 1 % of its speed limit, and whether any joint left its position limits;
  then ``rbfnn control --resume`` from the checkpoints, its first full period's MATE against
  the last checkpointed period's (both of the arm's true state);
- ``stall``: the controller stopped with SIGSTOP for 10 ms, then, later, for 50 ms. Reported:
  the misses each stall cost, whether the first faulted the arm, and that the second braked it
  and that the controller's recovery request brought it back.

- ``guard``: ``rbfnn control --robot ur5 --controller rbfnn-o --armature 0.1 --duration 20``
  (a rotor the model lacks) beside ``rbfnn run`` of the same with ``--command-delay 1``.
  Reported: each one's learning guard events (time, joint, action, the rotor it found), the
  wall clock's controller compute p99.9 and max and its misses, and the last period's MATE
  of each.

- ``runaway``: learning gone wrong on purpose. RBFNN-O with its learning guard switched off
  (``--param guard=false``) on SO-101 under ``--profile industrial``, where ``rbfnn run``
  diverges near 70 s: ``rbfnn control --supervise`` for 10 s, and the same unsupervised for
  90 s. Reported: the supervisor's trip (which limit, which joint, when), whether every joint
  stayed within its position limits (the arm's true state), and how the unsupervised run
  ended.

Every process is started here and stopped by its id. The machine's load moves the timing
figures: run it on an otherwise idle machine and quote the figures with the date it ran.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import rbfnn
from rbfnn.bench.pages import rewrite_tables
from rbfnn.io import write_json

PARTS = ("bare", "loop", "crash", "stall", "guard", "runaway")
MARK = "<!-- hardware -->"
PERIOD = 2 * np.pi


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "rbfnn.cli", *args]


def worst_mate(folder: Path) -> float:
    """The worst joint's MATE over the last period, from a run's metrics.json."""
    return float(max(json.loads((folder / "metrics.json").read_text())["MATE"]))


def loop_part(out: Path, duration: float) -> dict:
    """The whole loop against the simulation with the link's tick, ideal and industrial."""
    rows = {}
    for name, extra in (("ideal", []), ("industrial", ["--profile", "industrial"])):
        ctl, sim = out / f"control-{name}", out / f"run-{name}"
        sim_extra = [] if extra else ["--command-delay", "1"]
        subprocess.run(cli("control", "--robot", "ur5", "--controller", "rbfnn-o", "--duration",
                           str(duration), "--quiet", "--out", str(ctl), *extra),
                       check=True, capture_output=True, text=True)  # fmt: skip
        subprocess.run(cli("run", "--robot", "ur5", "--controller", "rbfnn-o", "--duration",
                           str(duration), "--quiet", "--out", str(sim), *extra, *sim_extra),
                       check=True, capture_output=True, text=True)  # fmt: skip
        timing = json.loads((ctl / "timing.json").read_text())
        wall, ref = worst_mate(ctl), worst_mate(sim)
        rows[name] = {"success_rate": timing["success_rate"], "ticks": timing["ticks"],
                      "missed": timing["missed"], "round_trip_us": timing["round_trip_us"],
                      "compute_us": timing["compute_us"], "mate_wall": wall, "mate_run": ref,
                      "arm_late": timing.get("arm_late"),
                      "arm_send_lag_us": timing.get("arm_send_lag_us"),
                      "ratio": wall / ref, "scheduling": timing["scheduling"],
                      "host_steal": timing.get("host_steal"),
                      "controller_scheduling": timing["controller_scheduling"]}  # fmt: skip
        print(f"loop {name}: {100 * timing['success_rate']:.3f} % in time, p99.9 round trip "
              f"{timing['round_trip_us']['p999']:.0f} us, MATE {wall:.3e} against "
              f"{ref:.3e} ({wall / ref:.2f} x)", flush=True)  # fmt: skip
    return rows


def bare_part(ticks: int = 20000) -> dict:
    """One run of ``benchmarks/bare_link.py --fifo``: its JSON figures."""
    script = Path(__file__).with_name("bare_link.py")
    done = subprocess.run([sys.executable, str(script), "--fifo", "--ticks", str(ticks)],
                          check=True, capture_output=True, text=True)  # fmt: skip
    row = json.loads(done.stdout.strip().splitlines()[-1])
    print(f"bare link: {100 * row['in_time']:.3f} % in time, p99.9 round trip "
          f"{row['round_trip_us']['p999']:.0f} us ({row['policy']})", flush=True)  # fmt: skip
    return row


def _stop(*procs: subprocess.Popen) -> None:
    """Kill those of ``procs`` still running, by their id, and reap them."""
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)


def _arm(folder: Path, duration: float, exit_after: float = 5.0):
    proc = subprocess.Popen(cli("arm", "--robot", "ur5", "--listen", "127.0.0.1:0", "--duration",
                                str(duration), "--exit-after", str(exit_after), "--quiet",
                                "--out", str(folder)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    line = proc.stdout.readline()
    if not line.startswith("rbfnn arm: listening on "):
        raise SystemExit(f"hardware: the arm did not start: {proc.stderr.read()}")
    return proc, line.rsplit(" ", 1)[1].strip()


def _period_mates(robot, traj, t: np.ndarray, q: np.ndarray, offset: float = 0.0) -> list[float]:
    """The worst joint's MATE of each full period of the arm's true state (its own records)."""
    qd = robot.configuration(traj.evaluate(t + offset)[0])
    e = np.array([robot.difference(a, b) for a, b in zip(q, qd, strict=True)])
    k = np.floor((t + 1e-9) / traj.period).astype(int)
    out = []
    for p in range(int(k.max())):
        sel = k == p
        out.append(float(np.abs(e[sel]).max()))
    return out


def crash_part(out: Path) -> dict:
    """SIGKILL at 60 s of arm time; the arm's braking; --resume from the checkpoints."""
    from rbfnn.experiment import ExperimentConfig, build_robot, build_trajectory
    from rbfnn.realtime.checkpoint import load_checkpoint
    from rbfnn.realtime.protocol import BRAKING, FAULTED
    from rbfnn.realtime.session import load_arm_log

    arm_dir, ctl_dir = out / "crash-arm", out / "crash-control"
    arm, address = _arm(arm_dir, 400.0)
    ctl = subprocess.Popen(cli("control", "--robot", "ur5", "--controller", "rbfnn-o", "--arm",
                               address, "--duration", "400", "--quiet", "--out", str(ctl_dir)),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        # The arm's clock starts at the controller's first command: wait for the checkpoint
        # that marks 9 periods (56.5 s), then for the rest of the 60 s.
        index = ctl_dir / "checkpoints" / "checkpoint.json"
        t0 = time.monotonic()
        while time.monotonic() - t0 < 300:
            if index.exists() and json.loads(index.read_text()).get("newest_period", 0) >= 9:
                break
            time.sleep(0.05)
        time.sleep(60.0 - 9 * PERIOD)
        killed_at = time.monotonic()
        os.kill(ctl.pid, signal.SIGKILL)
        ctl.wait(timeout=10)
        arm.wait(timeout=60)
    finally:
        _stop(ctl, arm)
    cfg = ExperimentConfig(robot="ur5", controller="rbfnn-o")
    robot = build_robot(cfg)
    traj = build_trajectory(cfg, robot)
    log = load_arm_log(arm_dir)
    brake = next(e for e in log.events if e["event"] == "brake")
    k = int(np.searchsorted(log.t, brake["t"]))
    limit = np.asarray(robot.velocity_limit, dtype=float)
    slow = np.all(np.abs(log.v[k:]) < 0.01 * limit, axis=1)
    settle = float(log.t[k + int(np.argmax(slow))] - log.t[k]) if slow.any() else float("nan")
    lo, hi = robot.angle_limits()
    x = robot.angles(log.q)
    inside = bool(np.all(x >= lo) and np.all(x <= hi))
    ckpt = load_checkpoint(ctl_dir / "checkpoints")
    running = ~np.isin(log.mode, (BRAKING, FAULTED))
    before = _period_mates(robot, traj, log.t[running], log.q[running])
    last_ckpt = before[ckpt.period - 1]
    # --resume: a spawned arm at the checkpoint's phase, two periods.
    res_dir = out / "resume-control"
    resume = cli("control", "--robot", "ur5", "--controller", "rbfnn-o", "--duration",
                 str(2 * PERIOD + 0.5), "--quiet", "--resume", str(ctl_dir / "checkpoints"),
                 "--out", str(res_dir))  # fmt: skip
    subprocess.run(resume, check=True, capture_output=True, text=True)
    after = json.loads((res_dir / "metrics.json").read_text())["MATE_by_period"]
    # A resumed run that faulted before its first full period has no period to compare.
    first = float(max(after[0])) if after else float("nan")
    row = {"killed_monotonic": killed_at, "brake_t": brake["t"], "brake": brake["detail"],
           "settle_s": settle, "within_limits": inside, "checkpoint_period": ckpt.period,
           "mate_last_checkpointed": last_ckpt, "mate_first_resumed": first,
           "resume_ratio": first / last_ckpt}  # fmt: skip
    print(f"crash: braked at t = {brake['t']:.3f} s ({brake['detail']}), below 1 % of the "
          f"speed limits {settle:.3f} s later, within limits: {inside}; resumed from period "
          f"{ckpt.period}: {first:.3e} against {last_ckpt:.3e} ({first / last_ckpt:.2f} x)",
          flush=True)  # fmt: skip
    return row


def stall_part(out: Path) -> dict:
    """SIGSTOP for 10 ms, then for 50 ms, with recovery requests."""
    from rbfnn.realtime.session import load_arm_log

    arm_dir, ctl_dir = out / "stall-arm", out / "stall-control"
    arm, address = _arm(arm_dir, 60.0, exit_after=2.0)
    ctl = subprocess.Popen(cli("control", "--robot", "ur5", "--controller", "rbfnn-o", "--arm",
                               address, "--duration", "60", "--recover", "--quiet", "--out",
                               str(ctl_dir)),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    marks = {}
    try:
        time.sleep(15.0)
        for name, seconds in (("10 ms", 0.010), ("50 ms", 0.050)):
            marks[name] = time.monotonic()
            ctl.send_signal(signal.SIGSTOP)
            time.sleep(seconds)
            ctl.send_signal(signal.SIGCONT)
            time.sleep(5.0)
        ctl.send_signal(signal.SIGINT)
        stopped_at = time.monotonic()
        try:
            ctl.wait(timeout=60)
            stopped = True
        except subprocess.TimeoutExpired:  # a finding, not the end of the benchmark
            stopped = False
            _stop(ctl)
        took = time.monotonic() - stopped_at
        arm.wait(timeout=30)
    finally:
        _stop(ctl, arm)
    log = load_arm_log(arm_dir)
    row = {"sigint": {"stopped": stopped, "s": took}}
    print(f"stall: SIGINT stopped the controller: {stopped}, in {took:.1f} s", flush=True)
    for name, t0 in marks.items():
        near = [e for e in log.events if t0 - 0.001 <= e["monotonic"] <= t0 + 1.0]
        kinds = [e["event"] for e in near]
        holds = [e for e in near if e["event"] == "hold"]
        misses = None
        if holds:  # the misses from the first hold to the next answered tick
            k = int(np.searchsorted(log.t, holds[0]["t"]))
            rt = log.round_trip[k - 1 :]
            misses = int(np.argmax(np.isfinite(rt))) if np.isfinite(rt).any() else None
        row[name] = {"events": kinds, "misses": misses, "braked": "brake" in kinds,
                     "recovered": "recover" in [e["event"] for e in log.events
                                                if e["monotonic"] >= t0]}  # fmt: skip
        print(f"stall {name}: {misses} misses, events {sorted(set(kinds))}", flush=True)
    return row


def guard_part(out: Path, duration: float = 20.0) -> dict:
    """The learning guard on the wall clock against the simulation's, on a rotor the model
    lacks."""
    ctl, sim = out / "guard-control", out / "guard-run"
    args = ("--robot", "ur5", "--controller", "rbfnn-o", "--armature", "0.1", "--duration",
            str(duration), "--quiet")  # fmt: skip
    subprocess.run(cli("control", *args, "--out", str(ctl)), check=True, capture_output=True,
                   text=True)  # fmt: skip
    subprocess.run(cli("run", *args, "--command-delay", "1", "--out", str(sim)), check=True,
                   capture_output=True, text=True)  # fmt: skip
    timing = json.loads((ctl / "timing.json").read_text())
    wall = json.loads((ctl / "run.json").read_text())["guard"]["events"]
    from rbfnn.result import Result

    ref = Result.load(sim / "result.npz").meta["guard"]["events"]

    def brief(events):
        return [{k: ev.get(k) for k in ("t", "joint", "action", "armature")} for ev in events]

    row = {"wall": brief(wall), "run": brief(ref), "compute_us": timing["compute_us"],
           "missed": timing["missed"], "ticks": timing["ticks"], "mate_wall": worst_mate(ctl),
           "mate_run": worst_mate(sim)}  # fmt: skip
    print(f"guard: wall clock {row['wall']}, rbfnn run {row['run']}, compute max "
          f"{timing['compute_us']['max']:.0f} us", flush=True)  # fmt: skip
    return row


def runaway_part(out: Path) -> dict:
    """RBFNN-O without its guard where it diverges, on the wall clock, with the supervisor and
    without."""
    from rbfnn.experiment import ExperimentConfig, build_robot
    from rbfnn.realtime.session import load_arm_log

    args = ("--robot", "so101", "--controller", "rbfnn-o", "--profile", "industrial",
            "--param", "guard=false", "--quiet")  # fmt: skip
    robot = build_robot(ExperimentConfig(robot="so101"))
    lo, hi = robot.angle_limits()
    row = {}
    for name, extra, duration in (("supervised", ["--supervise"], 10.0), ("free", [], 90.0)):
        ctl = out / f"runaway-{name}"
        done = subprocess.run(cli("control", *args, *extra, "--duration", str(duration),
                                  "--out", str(ctl)), capture_output=True, text=True)  # fmt: skip
        doc = json.loads((ctl / "run.json").read_text())
        log = load_arm_log(ctl / "arm")
        x = robot.angles(log.q[np.all(np.isfinite(log.q), axis=1)])
        trips = (doc.get("supervisor") or {}).get("trips", [])
        row[name] = {"returncode": done.returncode, "stop": log.counters.get("stop"),
                     "arm_t": float(log.t[-1]) if len(log.t) else 0.0,
                     "within_limits": bool(np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)),
                     "trips": [{k: tr.get(k) for k in ("t", "joint", "limit", "value", "bound")}
                               for tr in trips]}  # fmt: skip
        print(f"runaway {name}: {row[name]}", flush=True)
    return row


def _events(events: list[dict]) -> str:
    return "; ".join(f"t = {e['t']:g} s {e['joint']} {e['action']}"
                     + (f" ({e['armature']:.3g} kg m^2)" if e.get("armature") else "")
                     for e in events) or "none"  # fmt: skip


def table(doc: dict) -> str:
    """The page's section."""
    lines = [f"Measured by `python benchmarks/hardware.py` on {doc['date']}, {doc['machine']}."]
    bare = doc.get("bare")
    if bare:
        shown = "; ".join(f"{100 * b['in_time']:.3f} % in time, round trip p50 / p99.9 "
                          f"{b['round_trip_us']['p50']:.0f} / {b['round_trip_us']['p999']:.0f} us, "
                          f"its own send lag p99.9 {b['arm_send_lag_us']['p999']:.0f} us"
                          + ("" if b.get("host_steal_s") is None
                             else f", host steal {b['host_steal_s']:.2f} s")
                          for b in bare)  # fmt: skip
        lines += ["", f"The machine's own floor (`benchmarks/bare_link.py --fifo`, two bare "
                  f"processes, {bare[0]['ticks']} ticks, {bare[0]['policy']}"
                  + (", before and after the loop part" if len(bare) > 1 else "")
                  + f"): {shown}."]  # fmt: skip
    loop = doc.get("loop")
    if loop:
        lines += ["", "| loop | ticks in time | round trip p50 / p99.9 (us) | controller p99.9 "
                  "(us) | arm sent late: ticks (missed) | host steal | MATE, wall clock | "
                  "MATE, `rbfnn run` | ratio |",
                  "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for name, r in loop.items():
            rt, c = r["round_trip_us"], r["compute_us"]
            late = r.get("arm_late")
            late = "" if late is None else f"{late['ticks']} ({late['missed']})"
            steal = r.get("host_steal")
            steal = "" if steal is None else f"{steal['s']:.2f} s ({100 * steal['share']:.2f} %)"
            lines.append(
                f"| {name} | {100 * r['success_rate']:.3f} % of {r['ticks']} | "
                f"{rt['p50']:.0f} / {rt['p999']:.0f} | {c['p999']:.0f} | {late} | {steal} | "
                f"{r['mate_wall']:.3e} | {r['mate_run']:.3e} | {r['ratio']:.2f} |"
            )
    crash = doc.get("crash")
    if crash:
        lines += ["", f"Crash: SIGKILL at 60 s; the arm braked at t = {crash['brake_t']:.3f} s "
                  f"({crash['brake']}), every joint below 1 % of its speed limit "
                  f"{crash['settle_s']:.3f} s later, within its position limits: "
                  f"{crash['within_limits']}. `--resume` from period "
                  f"{crash['checkpoint_period']}: first full period "
                  f"{crash['mate_first_resumed']:.3e} rad against "
                  f"{crash['mate_last_checkpointed']:.3e} "
                  f"({crash['resume_ratio']:.2f} x)."]  # fmt: skip
    stall = doc.get("stall")
    if stall:
        stall = dict(stall)
        sigint = stall.pop("sigint", None)
        if sigint is not None:
            lines.append(
                "- SIGINT after the stalls: the controller "
                + (f"stopped and wrote its run in {sigint['s']:.1f} s." if sigint["stopped"]
                   else f"had not stopped {sigint['s']:.0f} s later and was killed.")
            )  # fmt: skip
        for name, r in stall.items():
            lines.append(
                f"- Stall of {name}: {r['misses']} misses; braked: {r['braked']}; "
                f"recovered: {r['recovered']}."
            )
    guard = doc.get("guard")
    if guard:
        c = guard["compute_us"]
        lines += ["", f"Guard (ur5, rotor 0.1 kg m^2 the model lacks): wall clock "
                  f"{_events(guard['wall'])}; `rbfnn run` {_events(guard['run'])}. Controller "
                  f"compute p99.9 {c['p999']:.0f} us, max {c['max']:.0f} us; {guard['missed']} "
                  f"of {guard['ticks']} ticks missed. Last period's MATE "
                  f"{guard['mate_wall']:.3e} rad (wall clock), {guard['mate_run']:.3e} rad "
                  "(`rbfnn run`)."]  # fmt: skip
    run = doc.get("runaway")
    if run:
        sup, free = run["supervised"], run["free"]
        trip = sup["trips"][0] if sup["trips"] else None
        said = ("no trip" if trip is None else f"tripped at t = {trip['t']:.3f} s on "
                f"{trip['joint']} ({trip['limit']} limit: {trip['value']:.4g} past "
                f"{trip['bound']:.4g})")  # fmt: skip
        lines += ["", f"Learning gone wrong (so101, industrial profile, RBFNN-O with its guard "
                  f"off): supervised, {said}; within its position limits: "
                  f"{sup['within_limits']}. Unsupervised, the arm stopped at t = "
                  f"{free['arm_t']:.3f} s ({free['stop']}); within its position limits: "
                  f"{free['within_limits']}."]  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--parts", default=",".join(PARTS), help=f"of {', '.join(PARTS)}")
    p.add_argument("--duration", type=float, default=120.0, help="s of the loop part's runs")
    p.add_argument("--json", default=None, help="write the figures as JSON")
    p.add_argument("--doc", default=None, help="a page whose section to rewrite")
    p.add_argument("--out", default=None, help="folder for the runs (default a temporary one)")
    args = p.parse_args(argv)
    parts = [x for x in args.parts.split(",") if x]
    bad = sorted(set(parts) - set(PARTS))
    if bad:
        p.error(f"unknown part(s) {', '.join(bad)}; known: {', '.join(PARTS)}")
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="rbfnn-hardware-"))
    import platform

    doc = {
        "date": time.strftime("%Y-%m-%d"),
        "rbfnn": rbfnn.__version__,
        "machine": f"{os.cpu_count()} cores ({platform.machine()}, {platform.system()})",
    }
    if "bare" in parts:
        doc["bare"] = [bare_part()]
    if "loop" in parts:
        doc["loop"] = loop_part(out, args.duration)
        if "bare" in parts:
            doc["bare"].append(bare_part())
    if "crash" in parts:
        doc["crash"] = crash_part(out)
    if "stall" in parts:
        doc["stall"] = stall_part(out)
    if "guard" in parts:
        doc["guard"] = guard_part(out)
    if "runaway" in parts:
        doc["runaway"] = runaway_part(out)
    text = table(doc)
    print(text)
    if args.json:
        write_json(args.json, doc)
    if args.doc:
        rewrite_tables(Path(args.doc), text, MARK)
    return 0


if __name__ == "__main__":
    sys.exit(main())
