"""Tracking indices: MATE, MAAE (the paper's Table I) and RMS, per joint over a time window."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = [
    "window_mask",
    "mate",
    "maae",
    "rms",
    "compute_metrics",
    "mate_by_period",
    "settled_period",
    "Trend",
    "trend",
]

#: A joint drifts when its last period's MATE exceeds its best period's by this factor, while it
#: is at least ``DRIFT_SHARE`` of the worst joint's: joints far below the worst move by tens of
#: percent from period to period as the others learn (2 to 6 % of the worst joint's error, at a
#: few urad, on a 48-joint chain) without setting the run's accuracy.
DRIFT_FACTOR, DRIFT_SHARE = 1.2, 0.1
#: A run is still learning while its worst joint fell by more than this share over its last
#: ``LEARNING_SPAN`` of the periods.
LEARNING_DROP, LEARNING_SPAN = 0.1, 0.2


def window_mask(t: np.ndarray, window: Any = None) -> np.ndarray:
    """Boolean mask of the samples of ``t`` inside a window.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times, s.
    window : None, float, or (t0, t1)
        ``None``: all samples. A float ``w``: the last ``w`` seconds, ``t >= t[-1] - w``
        (with a tolerance of a millionth of a step). A pair: ``t0 <= t <= t1``.

    Returns
    -------
    numpy.ndarray of bool, shape (N,)
    """
    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        raise ParameterError("Cannot compute metrics of an empty result.")
    eps = 1e-6 * (t[1] - t[0]) if len(t) > 1 else 0.0
    if window is None:
        mask = np.ones(len(t), dtype=bool)
    elif np.ndim(window) == 0:
        w = float(window)
        if not np.isfinite(w) or w <= 0:
            raise ParameterError(
                f"A metrics window must be a positive duration. Got {window} instead."
            )
        mask = t >= t[-1] - w - eps
    else:
        t0, t1 = (float(x) for x in window)
        if not t1 > t0:
            raise ParameterError(f"A metrics window (t0, t1) needs t1 > t0. Got {window} instead.")
        mask = (t >= t0 - eps) & (t <= t1 + eps)
    if not mask.any():
        raise ParameterError(
            f"The metrics window {window} holds no sample (the result spans {t[0]:g}-{t[-1]:g} s)."
        )
    return mask


def mate(e: np.ndarray) -> np.ndarray:
    """Maximum absolute tracking error per joint, ``max_t |e1(t)|``: (N, nv) -> (nv,)."""
    return np.abs(e).max(axis=0)


def maae(tau_fb: np.ndarray) -> np.ndarray:
    """Maximum absolute approximation error per joint, ``max_t |K2 e2(t)|`` (the paper's index).

    For the PD-family the feedback torque is exactly ``K2 e2``: (N, nv) -> (nv,).
    """
    return np.abs(tau_fb).max(axis=0)


def rms(e: np.ndarray) -> np.ndarray:
    """Root-mean-square tracking error per joint: (N, nv) -> (nv,)."""
    return np.sqrt(np.mean(np.square(e), axis=0))


def compute_metrics(
    t: np.ndarray, e: np.ndarray, tau_fb: np.ndarray, window: Any = None
) -> dict[str, list[float]]:
    """MATE, MAAE and RMS over ``window`` (see :func:`window_mask`), as JSON-able lists."""
    m = window_mask(t, window)
    return {
        "MATE": mate(e[m]).tolist(),
        "MAAE": maae(tau_fb[m]).tolist(),
        "RMS": rms(e[m]).tolist(),
    }


def mate_by_period(t: np.ndarray, e: np.ndarray, period: float) -> list[list[float]]:
    """MATE per joint over each full period ``[j T, (j + 1) T)`` of a run from ``t[0] = 0``.

    Parameters
    ----------
    t : numpy.ndarray, shape (N,)
        Sample times, s.
    e : numpy.ndarray, shape (N, nv)
        Tracking error.
    period : float
        ``T``, s (for a reference that never repeats, its metrics window).

    Returns
    -------
    list of list of float
        ``[n_periods][nv]``; empty when the run is shorter than one period.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return []
    h = t[1] - t[0]
    # A period is full once the run reaches its last tick, (j + 1) T - h.
    n = int(np.floor((t[-1] - t[0] + h) / period + 1e-9))
    if n < 1:
        return []
    edges = np.searchsorted(t, t[0] + np.arange(n + 1) * period - 1e-6 * h)
    a = np.abs(np.asarray(e, dtype=float))[: edges[-1]]
    return np.maximum.reduceat(a, edges[:-1], axis=0).tolist()


def settled_period(
    by_period: list[list[float]], final: float | None = None, factor: float = 2.0
) -> int | None:
    """The first period (from 1) whose worst joint is within ``factor`` times ``final`` (the
    worst joint at the end; default: of the last period), or None for no period."""
    if not by_period:
        return None
    final = max(by_period[-1]) if final is None else final
    return next((j + 1 for j, m in enumerate(by_period) if max(m) <= factor * final), None)


@dataclass(frozen=True)
class Trend:
    """How a run's error evolved, period by period (see :func:`trend`).

    Attributes
    ----------
    state : {"converged", "learning", "drifting", "short"}
    worst : list of float
        The worst joint's MATE in each period, rad (or m).
    drifting : list of int
        The joints whose last period exceeds their best by :data:`DRIFT_FACTOR`.
    """

    state: str
    worst: list[float]
    drifting: list[int]


def trend(by_period: list[list[float]]) -> Trend:
    """The verdict on a run from its MATE per period (:func:`mate_by_period`).

    - ``"drifting"``: some joint's last period is above :data:`DRIFT_FACTOR` times its best
      period (a learned error that grows back), and at least :data:`DRIFT_SHARE` of the worst
      joint's;
    - ``"learning"``: otherwise, if the worst joint fell by more than :data:`LEARNING_DROP` of
      its value over the last :data:`LEARNING_SPAN` of the periods (at least two): more time
      would still help;
    - ``"converged"``: neither; ``"short"``: fewer than three periods to judge.
    """
    M = np.asarray(by_period, dtype=float)
    if M.ndim != 2 or len(M) < 3:
        return Trend("short", M.max(axis=1).tolist() if M.ndim == 2 else [], [])
    worst = M.max(axis=1)
    rising = (M[-1] > DRIFT_FACTOR * M.min(axis=0)) & (M[-1] >= DRIFT_SHARE * worst[-1])
    drifting = np.flatnonzero(rising).tolist()
    back = max(2, int(np.ceil(LEARNING_SPAN * len(M))))
    before = worst[max(0, len(M) - 1 - back)]
    if drifting:
        state = "drifting"
    elif worst[-1] < (1.0 - LEARNING_DROP) * before:
        state = "learning"
    else:
        state = "converged"
    return Trend(state, worst.tolist(), drifting)
