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
#: A rise counts as a drift only where it exceeds this many times the spread of a window's
#: median about the trend (:func:`_spread`), from the periods before the last (a run at its
#: noise floor has a best window that is its luckiest draw, not a level it left). Over 47 to
#: 320 periods of white scatter the rise so measured has its 99.9th percentile at 7.2 to 9.2 of
#: them; of scatter with a lag-one correlation of 0.8, at 13 to 23.
TREND_NOISE = 10.0
#: A fall counts as learning where it exceeds this many times the same spread: a verdict of
#: "still learning" asks for more time, not for a change, so it is less guarded.
LEARNING_NOISE = 2.5
#: The last periods compared with the best are a window of this many (fewer in a short run):
#: their median against the lowest median of as many consecutive periods.
TREND_WINDOW = 5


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


def _spread(M: np.ndarray, w: int = 1) -> np.ndarray:
    """The robust standard deviation of the median of ``w`` periods' MATE about its trend, per
    joint (nv,): the larger of two estimates from ``M`` (n, nv), over ``sqrt w``; 0 with fewer
    than two changes.

    - ``1.4826 MAD / sqrt 2`` of the period-to-period changes: a steady drift does not enter
      it, but scatter that wanders over several periods enters only in part;
    - ``1.4826 MAD`` of the periods about their line, through the medians of the first and the
      second half of ``M`` at the halves' middle periods: wandering scatter enters in full, and
      a steady drift, being the line, does not.
    """
    changes = np.diff(M, axis=0)
    if len(changes) < 2:
        return np.zeros(M.shape[1])
    mad = np.median(np.abs(changes - np.median(changes, axis=0)), axis=0)
    steps = 1.4826 * mad / np.sqrt(2.0)
    n = len(M)
    h = n // 2
    k = np.arange(n, dtype=float)
    k1, k2 = np.median(k[:h]), np.median(k[n - h :])
    m1, m2 = np.median(M[:h], axis=0), np.median(M[n - h :], axis=0)
    about = M - (m1 + (m2 - m1) * ((k - k1) / (k2 - k1))[:, None])
    level = 1.4826 * np.median(np.abs(about), axis=0)
    return np.maximum(steps, level) / np.sqrt(w)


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

    - ``"drifting"``: some joint's last periods are above :data:`DRIFT_FACTOR` times its best
      (a learned error that grows back), at least :data:`DRIFT_SHARE` of the worst joint's,
      and above its best by more than :data:`TREND_NOISE` times the periods' spread. With
      ``w = min(TREND_WINDOW, max(1, n // 4))`` of ``n`` periods, "last" is the median of the
      last ``w`` periods and "best" the lowest median of ``w`` consecutive ones; the spread
      (:func:`_spread`) is that of a median of ``w`` periods about the trend, from the second
      half of the run before its last ``w`` periods;
    - ``"learning"``: otherwise, if the worst joint (the median of its last ``w`` periods) fell
      by more than :data:`LEARNING_DROP` of its value ``LEARNING_SPAN`` of the periods before
      (at least two), and by more than :data:`LEARNING_NOISE` times the spread above: more
      time would still help;
    - ``"converged"``: neither; ``"short"``: fewer than three periods to judge.
    """
    M = np.asarray(by_period, dtype=float)
    if M.ndim != 2 or len(M) < 3:
        return Trend("short", M.max(axis=1).tolist() if M.ndim == 2 else [], [])
    worst = M.max(axis=1)
    n = len(M)
    w = min(TREND_WINDOW, max(1, n // 4))
    tail = np.median(M[-w:], axis=0)
    windows = np.lib.stride_tricks.sliding_window_view(M, w, axis=0)  # (n - w + 1, nv, w)
    best = np.median(windows, axis=2).min(axis=0)
    spread = _spread(M[n // 2 : n - w], w)
    rising = (
        (tail > DRIFT_FACTOR * best)
        & (tail >= DRIFT_SHARE * np.median(worst[-w:]))
        & (tail - best > TREND_NOISE * spread)
    )
    drifting = np.flatnonzero(rising).tolist()
    back = max(2, int(np.ceil(LEARNING_SPAN * n)))
    end = max(1, n - back)  # the window of w periods that ends ``back`` periods before the last
    before = float(np.median(worst[max(0, end - w) : end]))
    now = float(np.median(worst[-w:]))
    noise = LEARNING_NOISE * float(_spread(worst[n // 2 : n - w, None], w)[0])
    if drifting:
        state = "drifting"
    elif now < (1.0 - LEARNING_DROP) * before and before - now > noise:
        state = "learning"
    else:
        state = "converged"
    return Trend(state, worst.tolist(), drifting)
