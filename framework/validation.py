"""Parameter checks with one message shape.

``"The 'K2' parameter of RBFNN must be positive. Got [-1, 3] instead."``
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .errors import ParameterError

__all__ = [
    "finite_array",
    "as_gain",
    "check_positive_scalar",
    "check_finite_scalar",
    "check_interval",
    "check_int",
    "check_choice",
    "check_flag",
    "fmt",
]


def fmt(value: object) -> str:
    """Render a value for an error message (arrays as short lists, on one line)."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, separator=", ", threshold=8, precision=6)
        return " ".join(text.split())  # the CLI prints an error as one line
    return repr(value) if isinstance(value, str) else str(value)


def _number(value: object) -> float:
    """``value`` as a float, NaN when it is not one real number (so that range checks reject it)."""
    try:
        return float(value) if np.ndim(value) == 0 else float("nan")  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")


def finite_array(
    value: object,
    name: str,
    owner: str,
    *,
    ndim: int = 1,
    shape: str | None = None,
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
    shape : str, optional
        The shape expected, as the message names it (``"(m, 3n)"``); with it the array must
        have exactly ``ndim`` dimensions.
    error : type
        The error raised (``ParameterError``, or ``TrajectoryError`` for trajectories).

    Returns
    -------
    numpy.ndarray
        ``value`` as floats, as many dimensions as given.

    Raises
    ------
    error
        Not numbers, too many (or, with ``shape``, too few) dimensions, or NaN/Inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        kind = "a number or an array of numbers" if shape is None else "an array of numbers"
        raise error(
            f"The '{name}' parameter of {owner} must be {kind}"
            f"{'' if shape is None else f' of shape {shape}'}. Got {fmt(value)} instead."
        ) from None
    if arr.ndim > ndim or (shape is not None and arr.ndim != ndim):
        if shape is not None:
            kind = f"an array of shape {shape}"
        elif ndim == 1:
            kind = "a scalar or a 1-D array"
        else:
            kind = f"an array of at most {ndim} dimensions"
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
    error: type[Exception] = ParameterError,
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
    error : type
        The error raised.

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    arr = finite_array(value, name, owner, error=error)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        kind = "non-negative" if allow_zero else "positive"
        shown = arr.tolist() if arr.ndim else float(arr)
        raise error(f"The '{name}' parameter of {owner} must be {kind}. Got {shown} instead.")
    if n is None:
        return np.atleast_1d(arr).copy()
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise error(
            f"The '{name}' parameter of {owner} must be a scalar or have one entry per joint "
            f"({n}). Got {arr.shape[0]} entries instead."
        )
    return arr.copy()


def check_positive_scalar(
    value: object,
    name: str,
    owner: str,
    *,
    allow_zero: bool = False,
    unit: str | None = None,
    error: type[Exception] = ParameterError,
) -> float:
    """Validate a positive (or non-negative) finite scalar and return it as ``float``.

    Parameters
    ----------
    value : object
    name, owner : str
        Parameter and class names, for the message.
    allow_zero : bool
        Accept zero (non-negative instead of positive).
    unit : str, optional
        The unit, named in the message: every failure then says "must be a positive number in
        seconds" (``unit="seconds"``).
    error : type
        The error raised.
    """
    kind = "non-negative" if allow_zero else "positive"
    if unit is not None:
        x = _number(value)
        if not (np.isfinite(x) and (x >= 0 if allow_zero else x > 0)):
            raise error(
                f"The '{name}' parameter of {owner} must be a {kind} number in {unit}. "
                f"Got {fmt(value)} instead."
            )
        return x
    arr = as_gain(value, name, owner, allow_zero=allow_zero, error=error)
    if arr.shape != (1,) or np.ndim(value) != 0:
        raise error(
            f"The '{name}' parameter of {owner} must be a scalar. Got {fmt(value)} instead."
        )
    return float(arr[0])


def check_finite_scalar(
    value: object, name: str, owner: str, *, error: type[Exception] = ParameterError
) -> float:
    """Validate one finite real number and return it as ``float``."""
    x = _number(value)
    if not np.isfinite(x):
        raise error(
            f"The '{name}' parameter of {owner} must be a finite number. Got {fmt(value)} instead."
        )
    return x


def check_interval(
    value: object,
    name: str,
    owner: str,
    low: float,
    high: float,
    *,
    error: type[Exception] = ParameterError,
) -> float:
    """Validate a number in the half-open interval ``[low, high)`` and return it as ``float``."""
    x = _number(value)
    if not low <= x < high:
        raise error(
            f"The '{name}' parameter of {owner} must be in [{low:g}, {high:g}). "
            f"Got {fmt(value)} instead."
        )
    return x


def check_int(value: object, name: str, owner: str, *, minimum: int = 1) -> int:
    """Validate an integer ``>= minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be an integer >= {minimum}. "
            f"Got {fmt(value)} instead."
        )
    return int(value)


def check_flag(value: object, name: str, owner: str) -> bool:
    """Validate a true-or-false parameter."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be true or false. Got {fmt(value)} instead."
        )
    return bool(value)


def check_choice(
    value: object, name: str, owner: str, choices: tuple[str, ...], *, other: str | None = None
) -> str:
    """Validate that ``value`` is one of ``choices``.

    ``other`` names what else the parameter accepts, checked elsewhere, for the message
    (``"an array of shape (m, 3n)"``).
    """
    if value not in choices:
        names = [repr(c) for c in choices] + ([] if other is None else [other])
        listed = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"
        listed = f"one of {listed}" if len(names) > 2 else listed
        raise ParameterError(
            f"The '{name}' parameter of {owner} must be {listed}. Got {fmt(value)} instead."
        )
    return str(value)
