#!/usr/bin/env python3
"""Mutate the core one change at a time and show which tests catch each mutation.

    .venv/bin/python scripts/mutations.py

Each mutation is a one-line change to the learning law, the leakage, the RK4 weights, the hold
interval or the batched kernel. The file is restored after its tests ran, whatever happens. A
mutation that no test catches is printed as SURVIVED and makes the exit code 1.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ["tests/test_engine.py", "tests/test_simulator.py", "tests/test_controllers.py"]

#: (what, file, text, mutated text)
MUTATIONS = [
    (
        "learning law: one run's rank-1 step scaled by 0.9",
        "framework/controllers/law.py",
        "        _dger(1.0, S, ge2, a=W, overwrite_a=True)\n        return ff, bound + sqrt",
        "        _dger(0.9, S, ge2, a=W, overwrite_a=True)\n        return ff, bound + sqrt",
    ),
    (
        "leakage: its sign flipped in a batch's stacked law",
        "framework/controllers/law.py",
        "W -= (self.leak * on)[:, :, None] * W",
        "W += (self.leak * on)[:, :, None] * W",
    ),
    (
        "RK4 weights: (1, 2, 2, 1) / 6 -> (2, 2, 2, 0) / 6 on the velocity",
        "framework/engine/integrators.py",
        "return q, v + h6 * (a1 + a4 + s23 + s23)",
        "return q, v + h6 * (a1 + a1 + s23 + s23)",
    ),
    (
        "hold interval: MBFF-avg's reference at the tick",
        "framework/controllers/mbff.py",
        "self.trajectory_.evaluate(t + xi * self.dt_)",
        "self.trajectory_.evaluate(t + 0.0 * xi * self.dt_)",
    ),
    (
        "batched kernel: a network group's feedforward halved",
        "framework/engine/kernels.py",
        "            ff_all[self.idx] += ffn",
        "            ff_all[self.idx] += 0.5 * ffn",
    ),
]


def main() -> int:
    survived = 0
    for what, rel, text, mutant in MUTATIONS:
        path = ROOT / rel
        original = path.read_text()
        if original.count(text) != 1:
            print(f"{what}: the text to mutate is not once in {rel}; update {__file__}")
            return 2
        try:
            path.write_text(original.replace(text, mutant))
            out = subprocess.run(
                [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *TESTS],
                cwd=ROOT,
                capture_output=True,
                text=True,
            ).stdout
        finally:
            path.write_text(original)
        failed = [
            line.split(" - ")[0][7:] for line in out.splitlines() if line.startswith("FAILED")
        ]
        print(f"{what}: " + ("SURVIVED" if not failed else f"caught by {len(failed)} test(s)"))
        for name in failed:
            print(f"    {name}")
        survived += not failed
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
