"""Parameter checks with one message shape.

``"The 'K2' parameter of RBFNN must be positive. Got [-1, 3] instead."``
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .errors import ParameterError

__all__ = ["finite_array", "as_gain", "check_positive_scalar", "check_int", "check_choice", "fmt"]


def fmt(value: object) -> str:
    """Render a value for an error message (arrays as short lists, on one line)."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, separator=", ", threshold=8, precision=6)
        return " ".join(text.split())  # the CLI prints an error as one line
    return repr(value) if isinstance(value, str) else str(value)


def finite_array(
    value: object,
    name: str,
    owner: str,
    *,
    ndim: int = 1,
    error: type[Exception] = ParameterError,
) -> np.ndarray:
    """A parameter as a finite float array of at most ``ndim`` dimensions.

    Parameters
    ----------
    value : object
        What was given.
    name, owner : str
        Parameter and class names, for the message.
    ndim : int
        Most dimensions allowed.
    error : type
        The error raised (``ParameterError``, or ``TrajectoryError`` for trajectories).

    Returns
    -------
    numpy.ndarray
        ``value`` as floats, as many dimensions as given.

    Raises
    ------
    error
        Not numbers, too many dimensions, or NaN/Inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(
            f"The '{name}' parameter of {owner} must be a number or an array of numbers. "
            f"Got {fmt(value)} instead."
        ) from None
    if arr.ndim > ndim:
        kind = "a scalar or a 1-D array" if ndim == 1 else f"an array of at most {ndim} dimensions"
        raise error(
            f"The '{name}' parameter of {owner} must be {kind}. Got an array of shape "
            f"{arr.shape} instead."
        )
    if not np.all(np.isfinite(arr)):
        shown = fmt(value) if np.ndim(value) == 0 else fmt(arr)  # None shows as None, not nan
        raise error(f"The '{name}' parameter of {owner} must be finite. Got {shown} instead.")
    return arr


def as_gain(
    value: ArrayLike,
    name: str,
    owner: str,
    n: int | None = None,
    *,
    allow_zero: bool = False,
) -> np.ndarray:
    """Validate a scalar or per-joint gain and broadcast it to shape ``(n,)``.

    Parameters
    ----------
    value : float or array_like, shape (n,)
        The gain.
    name, owner : str
        Parameter and class names, for the message.
    n : int, optional
        Number of joints; when ``None`` the value is returned as a 1-D array of its own length.
    allow_zero : bool
        Accept zeros (non-negative instead of positive).

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    arr = finite_array(value, name, owner)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        kind = "non-negative" if allow_zero else "positive"
        shown = arr.tolist() if arr.ndim else float(arr)
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be {kind}. Got {shown} instead."
        )
    if n is None:
        return np.atleast_1d(arr).copy()
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be a scalar or have one entry per joint "
            f"({n}). Got {arr.shape[0]} entries instead."
        )
    return arr.copy()


def check_positive_scalar(
    value: object, name: str, owner: str, *, allow_zero: bool = False
) -> float:
    """Validate a positive (or non-negative) finite scalar and return it as ``float``."""
    arr = as_gain(value, name, owner, allow_zero=allow_zero)
    if arr.shape != (1,) or np.ndim(value) != 0:
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be a scalar. Got {fmt(value)} instead."
        )
    return float(arr[0])


def check_int(value: object, name: str, owner: str, *, minimum: int = 1) -> int:
    """Validate an integer ``>= minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be an integer >= {minimum}. "
            f"Got {fmt(value)} instead."
        )
    return int(value)


def check_choice(value: object, name: str, owner: str, choices: tuple[str, ...]) -> str:
    """Validate that ``value`` is one of ``choices``."""
    if value not in choices:
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be one of {', '.join(map(repr, choices))}. "
            f"Got {fmt(value)} instead."
        )
    return str(value)
