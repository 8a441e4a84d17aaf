"""The figures of one run (``rbfnn run``): tracking error, torques, weight norms."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .figure import pyplot, save_figure

if TYPE_CHECKING:
    from ..result import Result

__all__ = ["run_figures"]


def run_figures(
    res: Result,
    out: Path,
    name: str = "run",
    units: list[tuple[str, str]] | None = None,
) -> list[Path]:
    """Tracking error, torques, and (if learned) weights of one run, as PNGs in ``out``.

    ``units``: each joint's ``(position, effort)`` units (:meth:`rbfnn.Robot.units`); default
    rad and N m. On an arm with prismatic joints the legend gives each joint's unit.
    """
    plt = pyplot()
    out = Path(out)
    paths = []
    n = res.nv
    units = units or [("rad", "N m")] * n
    mixed = len(set(units)) > 1
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 6.4), sharex=True)
    for j in range(n):
        label = f"joint {j + 1}" + (f" ({units[j][0]}, {units[j][1]})" if mixed else "")
        axes[0].plot(res.t, np.abs(res.e[:, j]), lw=0.8, label=label)
        axes[1].plot(res.t, res.tau[:, j], lw=0.8)
    pos = ", ".join(dict.fromkeys(u[0] for u in units))
    eff = ", ".join(dict.fromkeys(u[1] for u in units))
    axes[0].set_yscale("log")
    axes[0].set_ylabel(f"|e1| ({pos})")
    axes[0].set_title(f"{name}: tracking error")
    axes[0].legend(fontsize=7, ncol=min(n, 6))
    axes[1].set_ylabel(f"tau ({eff})")
    axes[1].set_xlabel("t (s)")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(save_figure(fig, out / "tracking.png"))
    if "weights" in res.extras:
        W = res.extras["weights"]
        fig, ax = plt.subplots(figsize=(9.0, 4.0))
        ax.plot(res.extras["t_state"], np.sqrt((W**2).sum(axis=1)), lw=1.0)
        ax.set_title(f"{name}: column norms ||W_i|| of the weights")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        paths.append(save_figure(fig, out / "weights.png"))
    return paths
