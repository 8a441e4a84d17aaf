"""The pages of ``docs/`` whose tables a benchmark script of ``benchmarks/`` writes."""

from __future__ import annotations

import os
from pathlib import Path

from ..io import write_text

__all__ = ["MARK", "rewrite_tables"]

#: The marker before and after the tables a script writes into its page.
MARK = "<!-- tables -->"


def rewrite_tables(path: str | os.PathLike, text: str, mark: str = MARK) -> None:
    """Put ``text`` between the two ``mark`` markers of the page at ``path`` (atomically).

    Raises
    ------
    SystemExit
        The page has not exactly two markers: the script's one-line error.
    """
    parts = Path(path).read_text().split(mark)
    if len(parts) != 3:
        raise SystemExit(f"{path}: expected two '{mark}' markers around the tables")
    write_text(path, parts[0] + mark + "\n" + text + mark + parts[2])
