"""Computed-torque control: ``tau = M(q) (q''_d + Kd e1' + Kp e1) + C(q, q') q' + G(q)``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pinocchio as pin

from ..errors import ParameterError
from ..validation import as_gain
from .base import Controller, _is_auto, check_model

if TYPE_CHECKING:
    from rbfnn.robots import Robot

__all__ = ["ComputedTorque"]


class ComputedTorque(Controller):
    """Computed torque (inverse dynamics) control by one RNEA call at the measured state.

    Parameters
    ----------
    kp : float, array_like of shape (nv,), or "auto"
        Position gain, 1/s^2. ``"auto"``: ``omega^2`` with ``omega`` from
        :func:`rbfnn.defaults.default_ctc_gains`.
    kd : float, array_like of shape (nv,), or "auto"
        Velocity gain, 1/s. ``"auto"``: ``2 omega`` (critically damped).
    model : Robot, optional
        Nominal model; default the robot the controller is set up for.

    Notes
    -----
    ``tau_ff = RNEA(q, q', q''_d)`` and ``tau_fb = M(q) (Kd e1' + Kp e1)``, so the paper's MAAE
    index of this controller is the magnitude of its feedback torque.
    """

    name = "ctc"
    _resolved = ("kp_", "kd_")

    def __init__(self, kp: Any = "auto", kd: Any = "auto", model: Robot | None = None) -> None:
        for name, val in (("kp", kp), ("kd", kd)):
            if not _is_auto(val):
                as_gain(val, name, "ComputedTorque")
        self.kp = kp
        self.kd = kd
        self.model = check_model(model, "ComputedTorque")

    def _setup(self, robot, trajectory, dt):
        from ..defaults import default_ctc_gains

        kp0, kd0 = default_ctc_gains(dt)
        n = robot.nv
        self.kp_ = as_gain(kp0 if _is_auto(self.kp) else self.kp, "kp", "ComputedTorque", n)
        self.kd_ = as_gain(kd0 if _is_auto(self.kd) else self.kd, "kd", "ComputedTorque", n)
        nominal = self.model if self.model is not None else robot
        if nominal.nv != robot.nv or nominal.nq != robot.nq:
            raise ParameterError(
                "The 'model' parameter of ComputedTorque must have the robot's dimensions "
                f"(nq={robot.nq}, nv={robot.nv}). Got nq={nominal.nq}, nv={nominal.nv} instead."
            )
        self._model, self._data = nominal.model, nominal.model.createData()

    def features(self, t, q_d, v_d, a_d):
        return a_d

    def step(self, e, de, q, v, feat):
        ff = pin.rnea(self._model, self._data, q, v, feat).copy()
        tau = pin.rnea(self._model, self._data, q, v, feat + self.kd_ * de + self.kp_ * e)
        return tau - ff, ff
