"""Argument types shared by the sub-commands."""

from __future__ import annotations

import argparse

__all__ = ["positive_float", "positive_int", "float_list", "int_list", "name_list"]


def positive_float(text: str) -> float:
    """argparse type: a number > 0."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not x > 0 or x != x or x == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return x


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        x = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if x < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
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


def name_list(text: str) -> list[str]:
    """argparse type: comma-separated names, e.g. ``ur5,panda`` (empty entries dropped)."""
    return [p.strip() for p in text.split(",") if p.strip()]
