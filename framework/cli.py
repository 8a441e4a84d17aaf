"""The ``rbfnn`` command line.

Every documented error (:class:`rbfnn.errors.RbfnnError`) becomes one line on stderr and exit
code 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .errors import RbfnnError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rbfnn`` (one sub-command per task)."""
    p = argparse.ArgumentParser(
        prog="rbfnn",
        description="Adaptive feedforward RBF neural-network control (RBFNN-O) and baselines "
        "for robot arms loaded from URDF.",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    from .commands import register_all

    register_all(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rbfnn`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RbfnnError as exc:
        if args.debug:
            raise
        print(f"rbfnn: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rbfnn: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
