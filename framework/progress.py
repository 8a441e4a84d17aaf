"""Progress bars (tqdm) for long runs: simulated seconds, or counts of runs.

On a terminal a bar redraws ten times a second; when the output is a file or a CI log it writes
a line every ten seconds instead of flooding it.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["bar"]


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
