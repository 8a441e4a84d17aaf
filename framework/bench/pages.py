"""The pages of ``docs/`` whose tables a benchmark script of ``benchmarks/`` writes."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..io import write_text

__all__ = ["MARK", "add_page_options", "rewrite_tables"]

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


def add_page_options(
    p: argparse.ArgumentParser, *, figure: bool = False, from_json: bool = False
) -> None:
    """The options every study script shares: ``--jobs``, ``--doc`` and, as asked, ``--figure``
    and ``--from-json``."""
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    p.add_argument("--doc", default=None, help="a page whose tables to rewrite")
    if figure:
        p.add_argument("--figure", default=None, help="where to write the figure (PNG)")
    if from_json:
        p.add_argument(
            "--from-json",
            default=None,
            metavar="FILE",
            help="write the tables from an earlier run's results.json instead of running",
        )
