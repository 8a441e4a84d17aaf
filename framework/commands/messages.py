"""How the command line speaks: one line per error, warning or log message on stderr."""

from __future__ import annotations

import sys
from collections.abc import Callable

__all__ = ["one_line", "warning_printer"]


def one_line(text: object) -> str:
    """``text`` on one line (runs of white space, newlines included, become one space)."""
    return " ".join(str(text).split())


def warning_printer(debug: bool = False) -> Callable[..., None]:
    """A ``warnings.showwarning`` that prints each distinct warning once, as one line.

    Once: a URDF's warnings come again each time the arm is loaded (a sweep loads it per run).
    """
    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = f"rbfnn: warning: {one_line(message)}"
        if debug:
            text += f" ({category.__name__} at {filename}:{lineno})"
        if text not in shown:
            shown.add(text)
            print(text, file=sys.stderr, flush=True)

    show.rbfnn_cli = True  # type: ignore[attr-defined]  # viewer.cli_warnings keeps it
    return show
