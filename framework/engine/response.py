"""The loop's actual response: each joint's rotor inertia from what a run measured and commanded.

The learning guard (:mod:`rbfnn.controllers.guard`) asks, within the first period and at a rise
of the error, how much rotor inertia each joint really moves. The data are the positions the
controller measured over those ticks, zero-phase filtered into velocities and accelerations,
and the torques it commanded, aligned by the loop's command delay
(:func:`rbfnn.identification.from_positions`). Nothing of the plant's true state enters them,
as on a real arm. Two fits explain the same data:

- the links held at the model's values (:func:`rbfnn.identification.fit`, as ``rbfnn identify
  --log``): every joint's inertia beyond the model's is rotor. A payload's is too, and with its
  coupling into the other joints' torques it comes out as many times its own inertia (3.2
  kg m^2 on a Kinova elbow for a 1 kg payload at the tool);
- the tool body's parameters fitted beside the joints' (:func:`rbfnn.identification.fit_payload`):
  the payload goes to the tool body. Its rotor estimate of a joint is the joint's armature
  plus what the body's change adds to the joint's peak inertia over the window
  (:attr:`~rbfnn.identification.PayloadFit.joint`): the body's inertia about a wrist's axis
  and that wrist's rotor are nearly one column, and their sum is what the data determine.

The links-held estimate, the more precise, stands unless the data show a payload: the tool fit's
residual over the excited joints (:func:`payload_shown`) is a small share of the links-held
fit's. A rotor explains the torques equally well under both fits, a payload only under the tool
fit. Then each joint's rotor is the tool fit's, with its standard deviation. A joint whose
command reached its effort limit within the window (:func:`saturated`) counts as not excited:
the actuator applied less than the recorded command, and the fit reads the difference as inertia
(0.41 kg m^2 on a hobby servo's wrist, 25 times its rotor). The guard's retune
makes the gains stiffer with the rotor, and too stiff gains on the true arm put the sampled loop
past its limit; a rotor taken too small leaves the learning to the guard's checks of each
period's error.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np

from ..defaults import PAYLOAD_SHOWN
from ..errors import RbfnnError

if TYPE_CHECKING:
    from collections.abc import Callable

    from rbfnn.robots import Robot

    from .recording import Recorder

__all__ = ["payload_shown", "response_estimator", "saturated"]


def response_estimator(
    robot: Robot,
    rec: Recorder,
    b: int | None,
    dt: float,
    command_delay: int,
    sensor_delay: int,
    measured: bool,
    limit: np.ndarray | None = None,
) -> Callable[[int, int], tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """``estimator(k0, k1) -> (armature, std, excited)`` of run ``b`` (None: one run).

    Parameters
    ----------
    robot : Robot
        The controller's model (the links the fit holds, and the armature's prior).
    rec : Recorder
        The run's records: the measured positions (``QM``, or ``Q`` on an exact-state loop)
        and the commanded torques (``FB + FF``).
    b : int or None
        The run's index in a batch.
    dt : float
        Control period, s.
    command_delay, sensor_delay : int
        Ticks of the loop's command and measurement delay.
    measured : bool
        Whether the records hold measured positions (a sensing chain).
    limit : numpy.ndarray, shape (nv,), optional
        The loop's torque saturation, N m or N (None: the loop applies every command).

    Returns
    -------
    callable
        Returns None where the ticks do not make a fit (too few, or a fit that fails).
    """
    from rbfnn.identification import fit, fit_payload, from_positions

    def estimate(k0: int, k1: int):
        Q = rec.QM if measured else rec.Q
        sel = slice(k0, k1)
        q = Q[sel] if b is None else Q[sel, b]
        tau = (rec.FB[sel] + rec.FF[sel]) if b is None else (rec.FB[sel, b] + rec.FF[sel, b])
        t = np.arange(k0, k1) * dt
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                data = from_positions(
                    robot, t, robot.angles(q), tau,
                    torque_delay=(command_delay + 0.5) * dt, position_delay=sensor_delay * dt,
                    source={"kind": "response"}, owner="the learning guard",
                )  # fmt: skip
                held = fit(robot, data, warn=False)
                tool = fit_payload(robot, data, held)
        except (RbfnnError, ValueError, np.linalg.LinAlgError):
            return None
        excited = held.excited["armature"]
        if limit is not None:
            excited = excited & ~saturated(limit, tau)
        if payload_shown(held.residual, tool.residual, excited):
            return np.maximum(tool.joint, 0.0), tool.joint_std, excited
        return held.armature, held.armature_std, excited

    return estimate


def saturated(limit: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The joints whose commanded torque reached the loop's saturation.

    Parameters
    ----------
    limit : numpy.ndarray, shape (nv,)
        Torque saturation, N m or N (a limit that is not finite and positive bounds nothing).
    tau : numpy.ndarray, shape (N, nv)
        Commanded torques over the window, N m or N.

    Returns
    -------
    numpy.ndarray of bool, shape (nv,)
    """
    lim = np.asarray(limit, dtype=float)
    bounded = np.isfinite(lim) & (lim > 0)
    peak = np.abs(np.asarray(tau, dtype=float)).max(axis=0)
    return bounded & (peak >= np.where(bounded, lim, np.inf))


def payload_shown(held: np.ndarray, tool: np.ndarray, excited: np.ndarray) -> bool:
    """Whether the tool fit explains the data markedly better than the links held.

    Parameters
    ----------
    held, tool : numpy.ndarray, shape (nv,)
        Each joint's RMS residual under the two fits, N m (N).
    excited : numpy.ndarray of bool, shape (nv,)
        The joints whose armature the data excite. Only these count: a joint the data do not
        excite keeps its prior in both fits, and what its residual holds is no evidence of a
        payload.

    Returns
    -------
    bool
        True where the excited joints' residuals have a sum of squares under the tool fit
        below :data:`rbfnn.defaults.PAYLOAD_SHOWN` of the links-held fit's. The sum is in the
        torques' own units, so the joints that carry the most torque weigh most: a payload
        shows there first (its weight), and a light wrist's filtered noise does not pass for
        one.
    """
    on = np.asarray(excited, bool) & np.isfinite(held) & np.isfinite(tool)
    if not on.any():
        return False
    h = float(np.sum(held[on] ** 2))
    t = float(np.sum(tool[on] ** 2))
    return t < PAYLOAD_SHOWN * h
