"""Small CSV files of numbers under a header: what recorded trajectories and waypoints are read
from. Every error names the file and is a :class:`~rbfnn.errors.ParameterError`."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from rbfnn.errors import ParameterError

__all__ = ["read_header", "read_numbers"]


def read_header(p: Path, what: str) -> tuple[list[str], list[list[str]]]:
    """The header's cells (stripped) and the rows below it; blank lines are skipped.

    Parameters
    ----------
    p : pathlib.Path
    what : str
        What the file holds, for the error of a missing one.
    """
    if not p.is_file():
        raise ParameterError(f"{p}: no such file ({what}).")
    try:
        with p.open(newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{p}: cannot be read as CSV ({exc}).") from None
    if not rows:
        raise ParameterError(f"{p}: empty; expected a header row, then rows of numbers.")
    return [c.strip() for c in rows[0]], rows[1:]


def read_numbers(p: Path, rows: list[list[str]], width: int, least: int = 1) -> np.ndarray:
    """The rows below the header as finite numbers, shape (K, width), at least ``least`` rows."""
    try:
        data = np.array([[float(c) for c in r] for r in rows], dtype=float)
    except ValueError as exc:
        raise ParameterError(
            f"{p}: every value below the header must be a number ({exc})."
        ) from None
    if data.ndim != 2 or data.shape[1] != width or len(data) < least:
        raise ParameterError(
            f"{p}: needs at least {least} row(s) of {width} values below the header, as many as "
            "the header has columns."
        )
    if not np.all(np.isfinite(data)):
        raise ParameterError(f"{p}: every value must be a finite number.")
    return data
