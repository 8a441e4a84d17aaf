"""Compare the speed figures of two versions of rbfnn, measured in alternation.

    python benchmarks/compare_speed.py --a 'old*.json' --b 'new*.json'

Each file is the ``--json`` of one ``rbfnn bench speed`` run. Run the two versions in turn on
the same machine (a, b, a, b, ...), so that both see the same noise, for example:

    for i in 1 2 3 4; do
      OLD/bin/rbfnn bench speed --rounds 5 --no-paper --json old$i.json
      NEW/bin/rbfnn bench speed --rounds 5 --no-paper --json new$i.json
    done

For each figure this prints the median over the runs of each version and the change of b
against a; the ratios (a tick against the ABA calls it contains, measured in the same round)
are the figures that the machine's noise moves least.
"""

from __future__ import annotations

import argparse
import glob
import json
import statistics
import sys

#: (label, path in the JSON, lower is better)
FIGURES = [
    ("UR5 RK4 tick, plant alone / 4 ABA", "details.ur5.ratio_rk4_plant", True),
    ("UR5 RK4 tick with PD / 4 ABA", "details.ur5.ratio_rk4_pd", True),
    ("UR5 RK4 tick with RBFNN-O / 4 ABA", "details.ur5.ratio_rk4_rbfnn_o", True),
    ("UR5 Euler tick with PD / ABA", "details.ur5.ratio_euler_pd", True),
    ("UR5 Euler tick with RBFNN-O / ABA", "details.ur5.ratio_euler_rbfnn_o", True),
    ("Panda RK4 tick with PD / 4 ABA", "details.panda.ratio_rk4_pd", True),
    ("Panda RK4 tick with RBFNN-O / 4 ABA", "details.panda.ratio_rk4_rbfnn_o", True),
    ("RBFNN-O call, Panda, m = 50, p50 (us)", "controller_p50_us", True),
    ("RBFNN-O call, Panda, m = 50, p99 (us)", "controller_p99_us", True),
    ("batch of 64 / one run, throughput", "batch_speedup_64", False),
    ("UR5 RK4 tick with PD / MuJoCo's step", "details.peers.mujoco_rk4.rbfnn_ratio", True),
    ("UR5 RK4 tick with PD / Drake RK3 step", "details.peers.drake_rk3.rbfnn_ratio", True),
]


def value(doc: dict, path: str) -> float | None:
    for key in path.split("."):
        if not isinstance(doc, dict) or key not in doc:
            return None
        doc = doc[key]
    return float(doc)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", required=True, help="glob of the first version's JSON files")
    ap.add_argument("--b", required=True, help="glob of the second version's JSON files")
    args = ap.parse_args(argv)
    runs = {}
    for side in ("a", "b"):
        files = sorted(glob.glob(getattr(args, side)))
        if not files:
            print(
                f"compare_speed: no file matches --{side} {getattr(args, side)!r}", file=sys.stderr
            )
            return 2
        runs[side] = [json.load(open(f)) for f in files]
    print(f"{len(runs['a'])} runs of a, {len(runs['b'])} of b; medians over the runs\n")
    print("| figure | a | b | b / a |")
    print("|---|---|---|---|")
    for label, path, _ in FIGURES:
        va = [v for v in (value(d, path) for d in runs["a"]) if v is not None]
        vb = [v for v in (value(d, path) for d in runs["b"]) if v is not None]
        if not va or not vb:
            continue
        ma, mb = statistics.median(va), statistics.median(vb)
        print(f"| {label} | {ma:.3g} | {mb:.3g} | {mb / ma:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
