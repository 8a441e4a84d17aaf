"""Progress bars (tqdm) for long runs: simulated seconds, or counts of runs.

On a terminal a bar redraws ten times a second; when the output is a file or a CI log it writes
a line every ten seconds instead of flooding it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

__all__ = ["bar", "progress_sink"]


def bar(total: float | None, label: str, unit: str = "s") -> Any:
    """A tqdm bar over ``total`` simulated seconds (``unit="s"``) or items.

    Updates are clamped at ``total``: simulated seconds are summed in floating point (a chunk
    of 4096 ticks of 0.01 s is not exactly 40.96 s), and a sum a hair over the total would make
    tqdm warn that it clamps the fraction.
    """
    from tqdm.auto import tqdm

    class _Bar(tqdm):
        def update(self, n: float = 1) -> bool | None:
            if self.total is not None:
                n = min(n, self.total - self.n)
            return super().update(n)

    tty = hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
    fmt = None
    if unit == "s":
        fmt = "{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]"
    return _Bar(
        total=None if total is None else round(total, 6),
        desc=label,
        unit=unit,
        bar_format=fmt,
        mininterval=0.1 if tty else 10.0,
    )


def progress_sink(progress: bool | str | Callable[[float], Any], total: float, label: str) -> Any:
    """A progress sink over simulated seconds: a tqdm bar, a user callable, or None.

    Parameters
    ----------
    progress : bool, str or callable
        True (a bar labelled ``label``), a string (a bar with that label), or a callable that
        receives the simulated seconds completed since its last call.
    total : float
        Simulated seconds of the whole run.
    label : str

    Returns
    -------
    object or None
        Something with ``update(seconds)`` and ``close()``, or None for no progress.
    """
    if not progress:
        return None
    if callable(progress):
        return _CallableProgress(progress)
    return bar(total, progress if isinstance(progress, str) else label)


class _CallableProgress:
    def __init__(self, fn: Callable[[float], Any]) -> None:
        self.fn = fn

    def update(self, seconds: float) -> None:
        self.fn(seconds)

    def close(self) -> None:
        pass
