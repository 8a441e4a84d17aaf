"""What each difference of the published procedure does to each row of Table I.

Replays the published procedure, then the same with one difference switched off at a time,
with all of them off, and the framework's correct-physics simulation; prints a Markdown table
of MATE (rad) per row and writes the figure of docs/published.md.

    python benchmarks/published_ablation.py --centers ../shared/paper/published_hidden_nodes.csv \
        --figure docs/published.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rbfnn.paper import PAPER_ROWS, PUBLISHED, paper_centers, run_paper
from rbfnn.published import DIFFERENCES, load_centers, replay

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--centers", default=None, help="RBFNN-O centres CSV (default: K-means)")
parser.add_argument("--duration", type=float, default=2000.0)
parser.add_argument("--jobs", type=int, default=2)
parser.add_argument("--figure", default=None, help="write the figure here (PNG)")
parser.add_argument("--json", default=None, help="write the numbers here")
args = parser.parse_args()

centers = load_centers(args.centers) if args.centers else paper_centers()
cases: dict[str, dict] = {
    "published procedure": replay(centers, duration=args.duration, jobs=args.jobs).metrics
}
for name in DIFFERENCES:
    cases[f"without {name}"] = replay(
        centers, fix=[name], duration=args.duration, jobs=args.jobs
    ).metrics
cases["without all six"] = replay(
    centers, fix=list(DIFFERENCES), duration=args.duration, jobs=args.jobs
).metrics
correct = run_paper(
    duration=args.duration, rows=PAPER_ROWS, centers=centers, jobs=args.jobs, progress=False
)
cases["correct physics (rbfnn paper)"] = {r: correct.metrics[r] for r in PAPER_ROWS}

print("| case | " + " | ".join(f"{r} MATE_1 / MATE_2" for r in PAPER_ROWS) + " |")
print("|---|" + "---|" * len(PAPER_ROWS))
print(
    "| printed in the paper | "
    + " | ".join(
        f"{PUBLISHED[r]['MATE'][0]:.3g} / {PUBLISHED[r]['MATE'][1]:.3g}" for r in PAPER_ROWS
    )
    + " |"
)
for case, m in cases.items():
    print(
        f"| {case} | "
        + " | ".join(f"{m[r]['MATE'][0]:.3g} / {m[r]['MATE'][1]:.3g}" for r in PAPER_ROWS)
        + " |"
    )

if args.json:
    Path(args.json).write_text(json.dumps(cases, indent=2))
if args.figure:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rbfnn.plots import COLORS, save_figure

    labels = [
        "printed",
        "published\nprocedure",
        "no plant\nslip",
        "MBFF at the\ndesired state",
        "all six\nfixed",
        "correct\nphysics",
    ]
    keys = [
        None,
        "published procedure",
        "without plant_slip",
        "without mbff_at_state",
        "without all six",
        "correct physics (rbfnn paper)",
    ]
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.4), sharey=True)
    x = np.arange(len(labels))
    w = 0.2
    for j, ax in enumerate(axes):
        for k, row in enumerate(PAPER_ROWS):
            vals = [
                PUBLISHED[row]["MATE"][j] if key is None else cases[key][row]["MATE"][j]
                for key in keys
            ]
            ax.bar(x + (k - 1.5) * w, vals, w, color=COLORS[row], label=row)
        ax.set_yscale("log")
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_title(f"MATE of link {j + 1}, last window")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("rad")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, args.figure)
    print(f"wrote {args.figure}")
