"""Tracking indices: MATE, MAAE (the paper's Table I) and RMS, per joint over a time window."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["window_mask", "mate", "maae", "rms", "compute_metrics"]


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
