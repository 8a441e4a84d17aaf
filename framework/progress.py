"""Progress bars (tqdm) for long runs: simulated seconds, or counts of runs.

On a terminal a bar redraws ten times a second; when the output is a file or a CI log it writes
a line every ten seconds instead of flooding it.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["bar"]


def bar(total: float | None, label: str, unit: str = "s") -> Any:
    """A tqdm bar over ``total`` simulated seconds (``unit="s"``) or items."""
    from tqdm.auto import tqdm

    tty = hasattr(sys.stderr, "isatty") and sys.stderr.isatty()
    fmt = None
    if unit == "s":
        fmt = "{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]"
    return tqdm(
        total=None if total is None else round(total, 6),
        desc=label,
        unit=unit,
        bar_format=fmt,
        mininterval=0.1 if tty else 10.0,
    )
