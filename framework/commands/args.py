"""Argument types shared by the sub-commands."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

__all__ = [
    "positive_float",
    "positive_int",
    "nonnegative_float",
    "fraction",
    "paper_duration",
    "float_list",
    "nonnegative_float_list",
    "int_list",
    "name_list",
    "point",
    "clearance_pair",
    "clearance_changes",
    "Parser",
    "HelpFormatter",
]


class HelpFormatter(argparse.HelpFormatter):
    """Help that ends each option with its default, unless the help already names it.

    Options without a meaningful default (None, False, an empty list) are left as they are.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text, default = action.help or "", action.default
        if (
            not action.option_strings
            or default in (None, [], argparse.SUPPRESS)
            or isinstance(default, bool)
            or "default" in text
        ):
            return action.help
        # '%' would be read as a format by argparse.
        return f"{text} (default {_shown(default)})".lstrip().replace("%", "%%")


def _shown(value) -> str:
    """A default as typed on the command line: ``0.5``, ``1,2,3``."""
    if isinstance(value, (list, tuple)):
        return ",".join(_shown(x) for x in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (exit code 2).

    ``rbfnn run: error: argument --duration: ... (see rbfnn run --help)`` rather than the
    whole usage block first. Sub-command parsers are of this class too, and show their
    options' defaults (:class:`HelpFormatter`). An option is matched by its whole name only:
    with argparse's abbreviations, ``rbfnn run --model 0.02`` was read as ``--model-armature
    0.02``, and every new option could change what an old command line meant.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(text: str, cast: type, ok: Callable[[float], bool], expected: str) -> Any:
    """``cast(text)`` if it parses and ``ok`` holds, else an argparse error naming ``expected``."""
    try:
        x = cast(text)
    except ValueError:
        x = None
    if x is None or not ok(x):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return x


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    return _number(text, float, lambda x: 0 < x < math.inf, "a positive finite number")


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _number(text, int, lambda x: x >= 1, "a positive integer")


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    return _number(text, float, lambda x: 0 <= x < math.inf, "a finite number >= 0")


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    return _number(text, int, lambda x: x >= 0, "an integer >= 0")


def positive_float_list(text: str) -> list[float]:
    """argparse type: comma-separated finite numbers > 0, e.g. ``131072`` or ``4096,4096,2048``."""
    out = float_list(text)
    if not out or not all(0 < x < float("inf") for x in out):
        raise argparse.ArgumentTypeError(
            f"expected finite numbers > 0 separated by commas, got {text!r}"
        )
    return out


def fraction(text: str) -> float:
    """argparse type: a number in ``[0, 1)``."""
    return _number(text, float, lambda x: 0 <= x < 1, "a number in [0, 1)")


def paper_duration(text: str) -> float:
    """argparse type: simulated seconds of the paper experiment, at least its 0.01 s period."""
    from ..paper import PAPER

    x = positive_float(text)
    dt = PAPER["control_dt"]
    if round(x / dt) < 1:
        raise argparse.ArgumentTypeError(
            f"expected at least one control period of the paper ({dt:g} s), got {text!r}"
        )
    return x


def int_list(text: str) -> list[int]:
    """argparse type: comma-separated positive integers, e.g. ``10,20,40``."""
    return [positive_int(p.strip()) for p in text.split(",") if p.strip()]


def float_list(text: str) -> list[float]:
    """argparse type: comma-separated numbers, e.g. ``0.5,1,2``."""
    out = []
    for p in text.split(","):
        p = p.strip()
        if not p:
            continue
        try:
            out.append(float(p))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected numbers separated by commas, got {text!r}"
            ) from None
    return out


def nonnegative_float_list(text: str) -> list[float]:
    """argparse type: comma-separated finite numbers >= 0, e.g. ``0.5,0,2``."""
    out = float_list(text)
    if not all(0 <= x < float("inf") for x in out):
        raise argparse.ArgumentTypeError(
            f"expected finite numbers >= 0 separated by commas, got {text!r}"
        )
    return out


def point(text: str) -> list[float]:
    """argparse type: a point ``X,Y,Z`` of three finite numbers, e.g. ``0.4,0,0.3``."""
    out = float_list(text)
    if len(out) != 3 or not all(math.isfinite(x) for x in out):
        raise argparse.ArgumentTypeError(f"expected X,Y,Z (three numbers, m), got {text!r}")
    return out


def name_list(text: str) -> list[str]:
    """argparse type: comma-separated names, e.g. ``ur5,panda`` (empty entries dropped)."""
    return [p.strip() for p in text.split(",") if p.strip()]


def clearance_pair(text: str) -> list[float]:
    """argparse type of ``--clearance FLOOR[,SELF]``: two distances >= 0, m (SELF by default
    :data:`rbfnn.trajectories.clearance.SELF_CLEARANCE`)."""
    from rbfnn.trajectories.clearance import SELF_CLEARANCE

    try:
        vals = nonnegative_float_list(text)
    except argparse.ArgumentTypeError:
        vals = []
    if not 1 <= len(vals) <= 2:
        raise argparse.ArgumentTypeError(
            f"expected FLOOR or FLOOR,SELF: one or two distances >= 0 in m; got {text!r}"
        )
    return [vals[0], vals[1] if len(vals) == 2 else SELF_CLEARANCE]


def clearance_changes(args: argparse.Namespace) -> dict[str, Any]:
    """``floor``, ``clearance``, ``srdf``, ``surroundings`` and ``allow_collision`` of
    ExperimentConfig from ``--floor``, ``--no-floor``, ``--clearance``, ``--srdf``,
    ``--surroundings`` and ``--allow-collision`` (the options a command does not have are left
    out)."""
    from ..errors import ParameterError

    if getattr(args, "no_floor", False) and getattr(args, "floor", None) is not None:
        raise ParameterError("The '--floor' and '--no-floor' options exclude each other.")
    out: dict[str, Any] = {}
    if getattr(args, "no_floor", False):
        out["floor"] = None
    elif getattr(args, "floor", None) is not None:
        out["floor"] = args.floor
    for name in ("clearance", "srdf", "surroundings"):
        if getattr(args, name, None) is not None:
            out[name] = getattr(args, name)
    if getattr(args, "allow_collision", False):
        out["allow_collision"] = True
    return out
