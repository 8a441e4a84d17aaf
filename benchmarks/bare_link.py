"""The machine's own floor for a 1 kHz loop between two processes: no rbfnn in it.

    python benchmarks/bare_link.py [--ticks 20000] [--fifo]

Two bare Python processes exchange a packet every millisecond over UDP loopback, as
``rbfnn arm`` and ``rbfnn control`` do: a paced "arm" sends a state and waits to the tick's
deadline with ``select()``; a "controller" answers each state after a small NumPy step (a
Gaussian layer of 50 nodes on 18 inputs). Both keep the garbage collector off; with ``--fifo``
both ask for ``SCHED_FIFO`` (the arm at 80, the controller at 70, as rbfnn's ends do). It
prints one JSON line: the share of ticks answered in time, the round trip's p50 and p99.9, and
how late the arm itself sent its states (p50, p99, p99.9, max), microseconds, and the CPU time
the machine's host took from it meanwhile (``host_steal_s``, from ``/proc/stat``).

``benchmarks/hardware.py`` runs it beside the whole loop, so that the share of ticks the
machine itself answers in time on the same day is next to rbfnn's.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import select
import socket
import subprocess
import sys
import time

import numpy as np


def _fifo(priority: int) -> str:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return "SCHED_FIFO"
    except (AttributeError, OSError):
        return "default"


def controller(port: int, fifo: bool) -> None:
    """Answer every state with its sequence number until the arm is silent for 3 s."""
    if fifo:
        _fifo(70)
    gc.disable()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(3.0)
    x = np.random.default_rng(0).normal(size=(50, 18))
    arm = ("127.0.0.1", port)
    sock.sendto(b"hello", arm)
    try:
        while True:
            data = sock.recv(2048)
            np.exp(-((x - 0.1) ** 2).sum(axis=1)).sum()
            sock.sendto(data[:8] + bytes(48), arm)
    except TimeoutError:
        pass


def _steal() -> float | None:
    """The host's steal since boot, s (``/proc/stat``), or None where the OS does not say."""
    try:
        with open("/proc/stat") as f:
            return int(f.readline().split()[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def arm(ticks: int, fifo: bool, dt: float = 1e-3) -> dict:
    """Start the controller, pace ``ticks`` states at ``dt``, and measure."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    cmd = [sys.executable, __file__, "--controller", str(port)] + (["--fifo"] if fifo else [])
    proc = subprocess.Popen(cmd)
    try:
        sock.settimeout(30.0)
        _, peer = sock.recvfrom(64)
        sock.setblocking(False)
        policy = _fifo(80) if fifo else "default"
        gc.disable()
        rt, lag = np.full(ticks, np.nan), np.zeros(ticks)
        steal0 = _steal()
        payload = bytes(100)
        deadline = time.perf_counter() + 0.1
        for k in range(ticks):
            while (left := deadline - time.perf_counter()) > 0:
                select.select((), (), (), left)
            sent = time.perf_counter()
            lag[k] = sent - deadline
            sock.sendto(k.to_bytes(8, "little") + payload, peer)
            # As rbfnn's arm: more than half a period late, its clock slips to the send.
            deadline = (sent if lag[k] > 0.5 * dt else deadline) + dt
            while (left := deadline - time.perf_counter()) > 0:
                if not select.select((sock,), (), (), left)[0]:
                    continue
                data = sock.recv(2048)
                if int.from_bytes(data[:8], "little") == k:
                    rt[k] = time.perf_counter() - sent
        gc.enable()
        steal1 = _steal()
    finally:
        proc.wait(timeout=30)
    us = 1e6
    return {
        "ticks": ticks,
        "policy": policy,
        "in_time": float(np.isfinite(rt).mean()),
        "host_steal_s": None if steal0 is None or steal1 is None else steal1 - steal0,
        "round_trip_us": {"p50": float(np.nanpercentile(rt, 50) * us),
                          "p999": float(np.nanpercentile(rt, 99.9) * us)},
        "arm_send_lag_us": {"p50": float(np.percentile(lag, 50) * us),
                            "p99": float(np.percentile(lag, 99) * us),
                            "p999": float(np.percentile(lag, 99.9) * us),
                            "max": float(lag.max() * us)},
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=20000, help="states sent, one per ms")
    p.add_argument("--fifo", action="store_true", help="both ends under SCHED_FIFO")
    p.add_argument("--controller", type=int, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.ticks < 1:
        p.error("--ticks must be at least 1")
    if args.controller is not None:
        controller(args.controller, args.fifo)
        return 0
    print(json.dumps(arm(args.ticks, args.fifo)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
