"""Profiles of real hardware classes: a sensing and an actuation chain to start from.

A profile names the loop a class of arms sees. Every value is a starting point: a setting given
beside the profile (``rbfnn run --profile industrial --command-delay 2``) replaces that one value.

``ideal``
    The exact state, at once, and the command as it is (the default; every table of the docs
    that names no profile is on it).
``industrial``
    A 1 kHz joint controller of a six-axis industrial or collaborative arm:

    - 2^17 counts a turn at the joint: a 17-bit absolute encoder, the common resolution of
      industrial servo motors (a finer motor-side encoder behind a gear only refines it);
    - the velocity as the backward difference of those counts, unfiltered, as a servo drive
      differences its encoder each cycle;
    - one tick (1 ms) of transport delay between the controller and the drives, the cycle of a
      fieldbus such as EtherCAT whose frame carries the command to the drive next cycle;
    - 0.02 kg m^2 of rotor inertia per joint that the URDF does not carry: a 2e-6 kg m^2
      servo rotor (a 100 W class motor) through a 100:1 harmonic drive, ``N^2 J_m``.
``hobby``
    A desktop arm of serial-bus hobby servos (SO-100/SO-101 class, Feetech STS3215):

    - 12-bit magnetic encoders, 4096 counts a turn (the AS5600 class sensor those servos carry);
    - the velocity as the difference of those counts through a 20 Hz first-order low-pass: one
      count a tick is 1.5 rad/s at 1 kHz, so the raw difference is mostly quantization;
    - one tick of measurement delay and one of command delay, a half-duplex bus that reads
      every servo and then writes every servo;
    - a no-load speed of 4.7 rad/s (0.222 s per 60 degrees at 7.4 V, the servo's data sheet),
      with the URDF's effort limits as the stall torque.

    - the servos' rotor inertia, 0.012 kg m^2 at each joint, in the arm itself: a coreless rotor
      of about 1e-7 kg m^2 through the servo's 1:345 gear train, ``345^2 x 1e-7``. It is
      hundreds of times an SO-101 wrist link's inertia and no URDF made from CAD carries it,
      but it is the gear train's, on the servo's data sheet, and the arm's models in the field
      declare it (MuJoCo Menagerie's SO-ARM100 puts ``armature="0.1"`` on every joint). So it
      is in the plant, in the controllers' model and in their default gains
      (``model_armature``, ``--model-armature``; 0 takes it out). Unknown to the controllers,
      it is not a disturbance but a wrong model: PD and RBFNN-O alike lose the wrist
      (``--model-armature 0 --armature 0.012``).

A profile sets no control rate: pass ``--rate`` for a loop slower than 1 kHz. The default gains
know the loop's delays and velocity estimate (:func:`loop_lag`): they are lowered until the
loop, linearized along the reference, is stable with a gain margin of 2
(:func:`rbfnn.defaults.default_gains`). The rotor inertia, quantization, noise, slew limit and
torque-speed envelope are what the controller meets unknown.
"""

from __future__ import annotations

from typing import Any

from ..errors import ParameterError
from ..sampled_loop import LoopLag
from .actuation import Actuation
from .sensing import Sensing

__all__ = [
    "PROFILES",
    "SENSING_KEYS",
    "ACTUATION_KEYS",
    "loop_lag",
    "loop_links",
    "profile_model_armature",
]

#: The settings of each profile, by the names of :class:`Sensing` and :class:`Actuation`.
PROFILES: dict[str, dict[str, Any]] = {
    "ideal": {},
    "industrial": {
        "encoder_counts": 2**17,
        "velocity": "diff",
        "command_delay": 1,
        "armature": 0.02,
    },
    "hobby": {
        "encoder_counts": 4096,
        "velocity": "diff:20",
        "sensor_delay": 1,
        "command_delay": 1,
        "no_load_speed": 4.7,
        "model_armature": 0.012,
    },
}

#: Loop settings by the names a configuration uses, and the parameter of Sensing they set.
SENSING_KEYS = {
    "encoder_counts": "encoder_counts",
    "encoder_resolution_m": "encoder_resolution_m",
    "position_noise": "position_noise",
    "velocity": "velocity",
    "velocity_noise": "velocity_noise",
    "sensor_delay": "delay",
    "noise_seed": "seed",
    "align_reference": "align_reference",
}
#: ... and the parameter of Actuation they set.
ACTUATION_KEYS = {
    "command_delay": "delay",
    "slew": "slew",
    "armature": "armature",
    "no_load_speed": "no_load_speed",
}


def loop_links(profile: str = "ideal", **overrides: Any) -> tuple[Sensing | None, Actuation | None]:
    """The sensing and actuation of ``profile``, with some of its values replaced.

    Parameters
    ----------
    profile : {"ideal", "industrial", "hobby"}
        See the module's notes.
    **overrides
        Settings by the names of :data:`SENSING_KEYS` and :data:`ACTUATION_KEYS`; a value of
        None keeps the profile's.

    Returns
    -------
    sensing, actuation : Sensing or None, Actuation or None
        None where the result is ideal.

    Raises
    ------
    rbfnn.errors.ParameterError
        An unknown profile or setting, or a bad value (named by its setting).
    """
    _check_profile(profile)
    unknown = sorted(set(overrides) - set(SENSING_KEYS) - set(ACTUATION_KEYS))
    if unknown:
        raise ParameterError(
            f"No loop setting(s) {unknown}; known: {sorted({**SENSING_KEYS, **ACTUATION_KEYS})}."
        )
    values = {**PROFILES[profile], **{k: v for k, v in overrides.items() if v is not None}}
    # A profile's model_armature belongs to the arm, not the loop (profile_model_armature).
    sensing = Sensing(**{SENSING_KEYS[k]: v for k, v in values.items() if k in SENSING_KEYS})
    actuation = Actuation(
        **{ACTUATION_KEYS[k]: v for k, v in values.items() if k in ACTUATION_KEYS}
    )
    return (None if sensing.ideal else sensing), (None if actuation.ideal else actuation)


def profile_model_armature(profile: str) -> float | None:
    """The rotor inertia that ``profile`` puts in the arm itself, kg m^2, or None.

    It belongs in the plant and in the controllers' model alike
    (``rbfnn.robots.with_armature(robot, value)``; ``ExperimentConfig`` and ``rbfnn run``
    apply it unless ``model_armature`` is given).

    Raises
    ------
    rbfnn.errors.ParameterError
        An unknown profile.
    """
    _check_profile(profile)
    return PROFILES[profile].get("model_armature")


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise ParameterError(
            f"The 'profile' setting must be one of {', '.join(PROFILES)}. Got {profile!r} instead."
        )


def loop_lag(sensing: Sensing | None, actuation: Actuation | None) -> LoopLag | None:
    """The linear part of a run's loop, for the default gains: its delays and velocity estimate.

    Parameters
    ----------
    sensing : Sensing or None
    actuation : Actuation or None

    Returns
    -------
    rbfnn.sampled_loop.LoopLag or None
        None where the loop has no delay and the controller reads the true velocity.
    """
    lag = LoopLag(
        sensor_delay=0 if sensing is None else sensing.delay,
        command_delay=0 if actuation is None else actuation.delay,
        velocity="true" if sensing is None else sensing.source,
        cutoff=None if sensing is None else sensing.cutoff,
    )
    return None if lag.ideal else lag
