"""Figure plumbing: matplotlib's non-interactive Agg backend, colours, atomic PNG saving."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io import atomic_write

if TYPE_CHECKING:
    from ..result import Result

__all__ = ["COLORS", "pyplot", "save_figure", "span"]

COLORS = {
    "PID": "tab:red",
    "MBFF": "tab:green",
    "RBFNN-L": "tab:orange",
    "RBFNN-O": "tab:blue",
    "CTC": "tab:purple",
    "MBFF-avg": "tab:olive",
    "Slotine-Li": "tab:brown",
    "ILC": "tab:pink",
}


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG atomically and close it."""
    plt = pyplot()
    p = Path(path)
    atomic_write(p, lambda fh: fig.savefig(fh, format="png", dpi=dpi, bbox_inches="tight"))
    plt.close(fig)
    return p


def span(res: Result, t0: float, t1: float) -> np.ndarray:
    """The samples of ``res`` with ``t0 <= t <= t1`` (bool mask)."""
    return (res.t >= t0 - 1e-9) & (res.t <= t1 + 1e-9)
