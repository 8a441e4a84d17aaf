"""Sub-commands of the ``rbfnn`` command line, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets ``func``.
"""

from __future__ import annotations

import argparse

from . import bench, identify, nodes, paper, realtime, robots, run, sweep, view

__all__ = ["register_all"]

MODULES = (paper, run, identify, robots, nodes, view, bench, sweep, realtime)


def register_all(sub: argparse._SubParsersAction) -> None:
    """Add every sub-command to ``sub``."""
    for mod in MODULES:
        mod.register(sub)
