"""Deliberately wrong nominal models for the model-based baselines (MBFF, computed torque).

A model-based controller is only as good as its model. :func:`perturbed` returns the robot with
its link masses and inertias scaled, by one factor (``masses x 1.2``) and optionally by a seeded
random factor per link, as a nominal model that differs from the plant.
"""

from __future__ import annotations

import numpy as np

from rbfnn.errors import ParameterError

from .robot import Robot, _check_mass_scale, _with_scaled_inertias

__all__ = ["perturbed"]


def perturbed(
    robot: Robot, mass_scale: float = 1.0, *, spread: float = 0.0, seed: int = 0
) -> Robot:
    """A copy of ``robot`` with scaled link masses and inertias.

    Body ``i``'s mass and rotational inertia are multiplied by ``mass_scale * u_i`` with
    ``u_i`` drawn uniformly in ``[1 - spread, 1 + spread]`` (seeded); centres of mass stay where
    they are. ``spread = 0`` is :meth:`Robot.scaled`.

    Parameters
    ----------
    robot : Robot
    mass_scale : float
        Common factor, > 0 (e.g. 1.2 for a model 20 % too heavy).
    spread : float
        Relative half-width of the per-link factor, in ``[0, 1)``.
    seed : int
        Seed of the per-link factors.

    Returns
    -------
    Robot
        Named ``"<name>*<mass_scale>"`` (with ``"~<spread>"`` when ``spread > 0``).

    Raises
    ------
    rbfnn.errors.ParameterError
        ``mass_scale <= 0`` or ``spread`` outside ``[0, 1)``.
    """
    _check_mass_scale(mass_scale, "perturbed")
    if not np.isfinite(spread) or not 0 <= spread < 1:
        raise ParameterError(
            f"The 'spread' parameter of perturbed must be in [0, 1). Got {spread} instead."
        )
    if spread == 0:
        return robot.scaled(mass_scale)
    rng = np.random.default_rng(seed)
    factors = mass_scale * rng.uniform(1 - spread, 1 + spread, robot.model.njoints - 1)
    return _with_scaled_inertias(robot, factors, f"{robot.name}*{mass_scale:g}~{spread:g}")
