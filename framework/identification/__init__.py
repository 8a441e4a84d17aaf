"""Identification of what an arm's URDF lacks: rotor inertia, friction, and its links.

Fit and apply, as scikit-learn's estimators do: :func:`fit` takes data (a run's
:class:`~rbfnn.Result` or a real arm's log, :mod:`~rbfnn.identification.data`) and returns an
:class:`Identification`, which saves to JSON and whose :meth:`~Identification.apply` gives a
copy of the :class:`~rbfnn.Robot` whose model carries the estimates. The regressor is
Pinocchio's joint-torque regressor with columns for each joint's armature, viscous and Coulomb
friction (:mod:`~rbfnn.identification.regressor`); the excitation that makes the data is an
optimized Fourier series (:func:`excitation_reference`). ``rbfnn identify`` and ``rbfnn run
--identify`` run it in closed loop (:func:`rbfnn.experiment.identify`).

>>> import rbfnn
>>> from rbfnn.identification import fit, from_result
>>> robot = rbfnn.robots.load("ur5")
>>> ident = fit(robot, from_result(rbfnn.Result.load("result.npz"), robot))  # doctest: +SKIP
>>> ident.save("identified.json")                                          # doctest: +SKIP
>>> model = ident.apply(robot)      # model.armature holds the estimate    # doctest: +SKIP
"""

from __future__ import annotations

from .data import (
    DEFAULT_CUTOFF,
    IdentificationData,
    from_csv,
    from_positions,
    from_result,
    load_log,
)
from .excitation import (
    EXCITATION_DURATION,
    EXCITATION_HARMONICS,
    EXCITATION_PERIOD,
    excitation_condition,
    excitation_reference,
)
from .fit import fit
from .model import Identification
from .payload import PayloadFit, fit_payload
from .regressor import (
    COULOMB_EPS,
    JOINT_PARAMETERS,
    base_parameters,
    joint_columns,
    link_regressor,
    link_torque,
    parameter_names,
    parameter_vector,
    regressor,
)

__all__ = [
    "fit",
    "fit_payload",
    "PayloadFit",
    "Identification",
    "IdentificationData",
    "from_positions",
    "from_result",
    "from_csv",
    "load_log",
    "excitation_reference",
    "excitation_condition",
    "regressor",
    "link_regressor",
    "link_torque",
    "joint_columns",
    "parameter_vector",
    "parameter_names",
    "base_parameters",
    "COULOMB_EPS",
    "JOINT_PARAMETERS",
    "DEFAULT_CUTOFF",
    "EXCITATION_PERIOD",
    "EXCITATION_HARMONICS",
    "EXCITATION_DURATION",
]
