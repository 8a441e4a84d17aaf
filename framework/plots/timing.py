"""The wall-clock loop's timing: a histogram of the round trips and the latency over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figure import pyplot, save_figure

__all__ = ["timing_figure"]


def timing_figure(t: np.ndarray, round_trip: np.ndarray, compute: np.ndarray, dt: float,
                  path: str | Path) -> Path:  # fmt: skip
    """Two panels: the histogram of the round trips (state sent to command in, us) and of the
    controller's own time, with the period marked; and the round trip over the run, the ticks
    whose command missed its tick marked at the period.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Arm time of each running tick, s.
    round_trip : numpy.ndarray, shape (N,)
        s; NaN where the command missed its tick.
    compute : numpy.ndarray, shape (M,)
        The controller's time per tick, s.
    dt : float
        The control period, s.
    path : str or pathlib.Path
        Where the PNG goes.
    """
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6))
    rt = np.asarray(round_trip, dtype=float) * 1e6
    ok = np.isfinite(rt)
    period = dt * 1e6
    top = max(period * 1.2, float(np.nanmax(rt)) if ok.any() else period)
    bins = np.linspace(0.0, top, 80)
    ax1.hist(rt[ok], bins=bins, color="tab:blue", alpha=0.7, label="round trip")
    ax1.hist(np.asarray(compute) * 1e6, bins=bins, color="tab:orange", alpha=0.6,
             label="controller compute")  # fmt: skip
    ax1.axvline(period, color="k", lw=1, ls="--", label=f"period ({period:.0f} us)")
    if ok.any():
        ax1.set_yscale("log")
    ax1.set_xlabel("us")
    ax1.set_ylabel("ticks")
    ax1.legend(fontsize=8)
    ax1.set_title(f"{100 * ok.mean():.3f} % of {len(rt)} ticks in time" if len(rt) else "no ticks")
    ax2.plot(t[ok], rt[ok], ",", color="tab:blue")
    miss = ~ok
    if miss.any():
        ax2.plot(t[miss], np.full(miss.sum(), period), "|", color="tab:red", ms=8,
                 label=f"missed ({int(miss.sum())})")  # fmt: skip
        ax2.legend(fontsize=8)
    ax2.axhline(period, color="k", lw=1, ls="--")
    ax2.set_xlabel("arm time (s)")
    ax2.set_ylabel("round trip (us)")
    fig.tight_layout()
    return save_figure(fig, path)
