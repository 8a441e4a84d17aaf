"""The ``rbfnn`` command line.

Every documented error (:class:`rbfnn.errors.RbfnnError`) becomes one line on stderr and exit
code 2; ``--debug`` (before or after the sub-command) shows the traceback instead. A bad option
is one line too (``rbfnn run: error: argument --duration: ...``, exit code 2), and so is every
warning (``rbfnn: warning: ...``). Ctrl-C exits with code 130, output closed early (``rbfnn
robots | head -2``) quietly with code 141.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from .commands.args import Parser
from .commands.messages import one_line, warning_printer
from .errors import RbfnnError

__all__ = ["main", "build_parser"]

#: Exit code when stdout is closed early: 128 + SIGPIPE, as a shell reports a process that
#: SIGPIPE ended.
EXIT_BROKEN_PIPE = 128 + 13


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("rbfnn")
    except PackageNotFoundError:  # a source tree that is not installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rbfnn`` (one sub-command per task)."""
    p = Parser(
        prog="rbfnn",
        description="Adaptive feedforward RBF neural-network control (RBFNN-O) and baselines "
        "for robot arms loaded from URDF.",
    )
    p.add_argument("--version", action="version", version=f"rbfnn {_version()}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    from .commands import register_all

    register_all(sub)
    _add_debug(p)
    return p


def _add_debug(parser: argparse.ArgumentParser) -> None:
    """Accept ``--debug`` after every (nested) sub-command too, with the same meaning."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sp in dict.fromkeys(action.choices.values()):  # aliases share a parser
                # SUPPRESS: a sub-command without it keeps what was given before it.
                sp.add_argument(
                    "--debug",
                    action="store_true",
                    default=argparse.SUPPRESS,
                    help="show tracebacks on errors",
                )
                _add_debug(sp)


class _LogFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"rbfnn: {record.levelname.lower()}: {one_line(record.getMessage())}"


@contextmanager
def _cli_warnings() -> Iterator[None]:
    """Every warning and rbfnn log message as one ``rbfnn: warning: ...`` line on stderr.

    Only while the command runs: importing the library changes nothing.
    """
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_LogFormatter())
    log = logging.getLogger("rbfnn")
    with warnings.catch_warnings():
        warnings.showwarning = warning_printer(debug=False)
        log.addHandler(handler)
        try:
            yield
        finally:
            log.removeHandler(handler)


def _stdout_closed() -> int:
    """stdout's reader went away: send what is still buffered nowhere, exit quietly.

    As the Python documentation advises (signal module, "Note on SIGPIPE"), so that the
    interpreter's flush at exit does not fail again.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout has no file descriptor
        pass
    return EXIT_BROKEN_PIPE


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rbfnn`` console script."""
    with _cli_warnings():
        try:
            try:
                code = _main(argv)
            except SystemExit:  # --help, --version, a bad option: their output too
                sys.stdout.flush()
                raise
            sys.stdout.flush()  # a closed pipe shows here, not at exit
            return code
        except BrokenPipeError:
            return _stdout_closed()
        except KeyboardInterrupt as exc:  # a run's message says what it saved
            print("rbfnn: interrupted" + (f": {exc}" if str(exc) else ""), file=sys.stderr)
            return 130


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.debug:
        warnings.showwarning = warning_printer(debug=True)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RbfnnError as exc:
        if args.debug:
            raise
        print(f"rbfnn: error: {one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
