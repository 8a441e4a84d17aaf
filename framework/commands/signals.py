"""Signals of the commands that run "until Ctrl-C"."""

from __future__ import annotations

__all__ = ["honour_ctrl_c"]


def honour_ctrl_c() -> None:
    """Make SIGINT raise KeyboardInterrupt while a command serves "until Ctrl-C".

    A shell without job control starts background commands with SIGINT ignored, and Python
    leaves it ignored, so without this ``rbfnn view DIR &`` or ``rbfnn control ... &`` in a
    script would not stop on ``kill -INT``. The commands that run until Ctrl-C ask for it, so
    they take it back.
    """
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
