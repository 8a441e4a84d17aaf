"""Controllers and their registry by name.

``CONTROLLERS["rbfnn-o"]`` is a factory; :func:`make_controller` builds one from a name and
keyword parameters, and accepts a class or an instance too. A new controller subclasses
:class:`Controller` (or :class:`PDController`), and is registered by adding its factory to
:data:`CONTROLLERS`; see ``docs/architecture.md``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from functools import partial
from typing import Any

from ..deprecation import is_deprecated
from ..errors import ParameterError
from .base import Controller, NetworkTerms, PDController, PDTerms, check_step_output
from .ctc import ComputedTorque
from .ilc import ILC
from .knowledge import Knowledge
from .law import SwitchingDelta
from .mbff import MBFF
from .pid import PID
from .rbfnn import RBFNN, FrozenRBFNN
from .slotine_li import SlotineLi
from .supervisor import Supervisor

__all__ = [
    "Controller",
    "PDController",
    "PDTerms",
    "NetworkTerms",
    "SwitchingDelta",
    "PID",
    "MBFF",
    "ComputedTorque",
    "RBFNN",
    "FrozenRBFNN",
    "Knowledge",
    "SlotineLi",
    "ILC",
    "Supervisor",
    "CONTROLLERS",
    "make_controller",
    "parameter_names",
    "check_step_output",
]

#: Controller factories by name (the CLI and sweeps use these).
CONTROLLERS: dict[str, Callable[..., Controller]] = {
    "pd": PDController,
    "pid": PID,
    "mbff": MBFF,
    "mbff-avg": partial(MBFF, average=True),
    "ctc": ComputedTorque,
    "rbfnn": RBFNN,
    "rbfnn-o": partial(RBFNN, centers="kmeans"),
    "rbfnn-l": partial(RBFNN, centers="lattice"),
    "rbfnn-frozen": FrozenRBFNN,
    "slotine-li": SlotineLi,
    "ilc": ILC,
}


def _registered(name: str) -> Callable[..., Controller]:
    """The factory registered as ``name`` (case-insensitive)."""
    try:
        return CONTROLLERS[name.lower()]
    except KeyError:
        raise ParameterError(
            f"Unknown controller {name!r}; expected one of {', '.join(sorted(CONTROLLERS))}."
        ) from None


def parameter_names(
    spec: str | Callable[..., Controller], *, deprecated: bool = False
) -> tuple[str, ...] | None:
    """The keyword parameters a controller takes, in signature order.

    Parameters
    ----------
    spec : str or callable
        A registry name (case-insensitive) or a factory (class, ``functools.partial``).
    deprecated : bool
        Include the old names of renamed parameters (accepted, with a warning, for one
        release; see :mod:`rbfnn.deprecation`).

    Returns
    -------
    tuple of str, or None
        ``None`` when the factory takes any keyword (``**kwargs``) or has no inspectable
        signature.

    Raises
    ------
    rbfnn.errors.ParameterError
        Unknown registry name.
    """
    if isinstance(spec, str):
        spec = _registered(spec)
    try:
        sig = inspect.signature(spec)
    except (TypeError, ValueError):
        return None
    if any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
        return None
    return tuple(
        name
        for name, p in sig.parameters.items()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        and (deprecated or not is_deprecated(p))
    )


def make_controller(spec: str | type | Controller, **params: Any) -> Controller:
    """Build a controller from a registry name, a class, or return an instance as is.

    Parameters
    ----------
    spec : str, type or Controller
        E.g. ``"rbfnn-o"`` (case-insensitive), ``RBFNN``, or ``RBFNN(...)``.
    **params
        Keyword parameters of the controller.

    Raises
    ------
    rbfnn.errors.ParameterError
        Unknown name, or parameters the controller does not take.
    """
    if isinstance(spec, Controller):
        if params:
            raise ParameterError("make_controller got an instance and parameters; pass one.")
        return spec
    if isinstance(spec, str):
        factory = _registered(spec)
    elif isinstance(spec, type) and issubclass(spec, Controller):
        factory = spec
    else:
        raise ParameterError(
            f"A controller must be a name, a Controller class or instance. Got {spec!r} instead."
        )
    names = parameter_names(factory, deprecated=True)
    unknown = sorted(set(params) - set(names)) if names is not None else []
    if unknown:
        label = spec if isinstance(spec, str) else factory.__name__
        raise ParameterError(
            f"Controller {label!r} has no parameter(s) {', '.join(map(repr, unknown))}; its "
            f"parameters are {', '.join(parameter_names(factory) or ())}."
        )
    try:
        return factory(**params)
    except TypeError as exc:
        raise ParameterError(f"Bad parameters for controller {spec!r}: {exc}") from None
