"""One closed-loop experiment from plain configuration (names and numbers).

:class:`ExperimentConfig` holds everything a run depends on as JSON-able values: the robot by
name or path, the controller by registry name with its parameters, the reference, what the
plant adds to the URDF (friction, payload) and how the model-based controllers' nominal model
is wrong, and which engine integrates the plant (Pinocchio or MuJoCo). :func:`build` turns it
into the objects (robot, trajectory, plant, nominal model, controller), and
:meth:`Experiment.run` simulates. ``rbfnn run`` is this module behind a
command line; sweeps build many configurations and reuse the ``build_*`` steps.

>>> from rbfnn.experiment import ExperimentConfig, build
>>> exp = build(ExperimentConfig(robot="ur5", controller="rbfnn-o", duration=10.0))
>>> result = exp.run()                                             # doctest: +SKIP
>>> exp.metrics_doc(result)["MATE"]                                # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import inspect
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rbfnn.trajectories.fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD
from rbfnn.trajectories.recorded import RECORDED_SUFFIXES
from rbfnn.trajectories.toolpath import TOOL_PATHS

from .controllers import CONTROLLERS, Controller, make_controller
from .defaults import DEFAULT_M
from .deprecation import DEPRECATED, renamed
from .engine import Actuation, Sensing
from .engine.plant import ENGINES, mujoco_steps
from .engine.profiles import ACTUATION_KEYS, SENSING_KEYS, loop_links, profile_model_armature
from .errors import ParameterError, SimulationInterrupted
from .simulator import Plant, simulate
from .validation import check_choice, check_int, check_positive_scalar

if TYPE_CHECKING:
    from rbfnn.robots import Robot
    from rbfnn.trajectories import PeriodicTrajectory

    from .identification import Identification
    from .result import Result

__all__ = [
    "ExperimentConfig",
    "Experiment",
    "build",
    "build_robot",
    "build_trajectory",
    "build_reference",
    "clearance_setup",
    "check_reference",
    "Reference",
    "build_plant",
    "build_nominal",
    "build_controller",
    "TRAJECTORIES",
    "identify",
    "Identified",
]

#: Reference kinds: ``"auto"`` is the paper's ``[sin t, cos t]`` on the paper arm and a random
#: Fourier series (:meth:`rbfnn.trajectories.FourierTrajectory.random`) on any other arm;
#: ``"quasiperiodic"`` is a member of the family that never repeats
#: (:meth:`rbfnn.trajectories.QuasiPeriodicTrajectory.random`, the same seed, period and
#: harmonics); ``"circle"`` and ``"eight"`` are tool paths in Cartesian space
#: (:mod:`rbfnn.trajectories.toolpath`) of ``frame``, about ``center``, of size ``radius``;
#: ``"path"`` is a cycle through the joint waypoints or tool points of the file ``points``
#: (:mod:`rbfnn.trajectories.waypoints`).
TRAJECTORIES = ("auto", "fourier", "paper", "quasiperiodic", "circle", "eight", "path")


@dataclass
class ExperimentConfig:
    """Everything one run depends on, as plain values (JSON-able with :meth:`to_dict`).

    Attributes
    ----------
    robot : str
        Registry name (``rbfnn.robots.available()``), ``"chain<N>"``, or a URDF path.
    lock_joints : list of str, optional
        Joints to lock (in addition to a registered arm's own locks).
    inertia : {"repair", "strict"}
        A link inertia slightly off physical (a CAD export's rounding) is repaired to the
        nearest consistent one with a warning, or refused (:meth:`rbfnn.Robot.from_urdf`).
    controller : str
        Controller registry name (``rbfnn.CONTROLLERS``), e.g. ``"rbfnn-o"``, ``"pd"``,
        ``"mbff"``.
    params : dict
        Controller parameters (``{"m": 20, "K1": 5.0}``); the rest take their defaults.
    duration : float
        Simulated time, s.
    rate : float
        Control rate, Hz (the control period is ``1 / rate``).
    substeps : int
        Plant integration steps per control period.
    integrator : {"rk4", "euler"}
        The Pinocchio plant's integrator (a MuJoCo plant has its own, below: "rk4" only).
    plant : {"pinocchio", "mujoco"}
        The engine that integrates the arm (:class:`rbfnn.Plant`): Pinocchio's ABA, or MuJoCo
        (the ``mujoco`` extra), on an MJCF written from the URDF or on ``mjcf``.
    mjcf : str, optional
        The user's MJCF file of the arm, its joints named as the URDF's (plant "mujoco" only).
        Its own damping, armature, frictionloss and joint limits act; ``viscous`` and
        ``coulomb`` add to them; a ``payload`` is refused (add it to the file).
    mujoco_integrator : {"RK4", "Euler", "implicit", "implicitfast"}
        MuJoCo's integrator (plant "mujoco" only).
    mujoco_timestep : float, optional
        MuJoCo's step, s, dividing the control period (plant "mujoco" only). Default: the
        control period over ``substeps``.
    trajectory : {"auto", "fourier", "paper", "quasiperiodic", "circle", "eight", "path"} or str
        See :data:`TRAJECTORIES`; or the path of a recorded joint trajectory, a ``.csv`` or
        ``.npy`` file (:mod:`rbfnn.trajectories.recorded`).
    frame : str, optional
        The frame a tool path moves (``circle``, ``eight``); default the arm's tool frame.
    center : list of 3 float, optional
        The tool path's centre in the base frame, m; default where the frame is at the start
        configuration (:func:`rbfnn.trajectories.toolpath.start_configuration`).
    radius : float, optional
        The circle's radius, the eight's half-width, m; default 0.1 m, at most 0.15 times the
        chain's length (:func:`rbfnn.trajectories.toolpath.default_size`).
    orientation : {"free", "hold"}
        A tool path's orientation: left free, or held at the start configuration's.
    start : list of float, optional
        A tool path's start configuration, joint coordinates (one per velocity DOF); default
        the most manipulable of seeded ones from which the path solves
        (:func:`rbfnn.trajectories.toolpath.path_reference`).
    points : str, optional
        The CSV of waypoints of ``trajectory="path"``: joint waypoints or tool points
        (:mod:`rbfnn.trajectories.waypoints`).
    speed : float, optional
        The speed that times the waypoints, rad/s along joint waypoints, m/s along tool
        points; default: the file's ``t`` column, else evenly over ``period``.
    cycle : float, optional
        The period of a recorded trajectory (``trajectory`` a ``.csv`` or ``.npy`` file), s;
        default detected (:func:`rbfnn.trajectories.recorded.detect_period`).
    smoothing : float, optional
        The noise of a recorded trajectory's samples, rad, which sets its smoothing spline;
        default estimated from them (:func:`rbfnn.trajectories.recorded.noise_level`).
    family : int
        With 0 (default) an RBFNN places its nodes on its own reference. With ``F > 0`` it
        places them on ``F`` other members of the reference's family instead (seeds
        ``seed + 1 .. seed + F``), so that the reference it runs on is one it has not seen:
        K-means over their ``Z_d`` for RBFNN-O, the smallest lattice of at least ``m`` nodes
        over their range for RBFNN-L (:func:`rbfnn.nodes.family_centers`).
    family_seed : int
        The family of a quasi-periodic reference (its centre and its components' curves;
        ``seed`` then picks the member, its components' phases).
    period : float
        Period of the Fourier reference or the tool path, s.
    harmonics : int
        Harmonics of the Fourier reference.
    seed : int, optional
        Seed of the Fourier reference. None (default): the checked default
        (:func:`rbfnn.trajectories.checked_reference`), the first seed from 0 whose reference
        keeps the clearances; :attr:`Experiment.seed` is the one it took.
    margin : float
        Fraction of each joint limit the Fourier reference keeps free.
    amplitude : float
        Largest excursion of the Fourier reference from its centre, rad (or m).
    viscous, coulomb : float or list of float
        Joint friction in the plant only: N m s/rad, and N m.
    payload : float
        Mass at the tool, in the plant only, kg.
    payload_offset : list of 3 float
        Its position in the tool frame, m.
    nominal_scale : float
        The model-based controllers' (MBFF, CTC) nominal model has link masses and inertias
        times this factor.
    nominal_spread : float
        ... and times a seeded per-link factor in ``[1 - spread, 1 + spread]``.
    nominal_seed : int
        Seed of the per-link factors.
    profile : {"ideal", "industrial", "hobby"}
        The loop a class of hardware sees (:mod:`rbfnn.engine.profiles`): what the controller
        measures and what the plant receives. The settings below replace its values one by
        one; None keeps the profile's.
    encoder_counts, encoder_resolution_m, position_noise, velocity, velocity_noise
        What the controller measures (:class:`rbfnn.Sensing`): counts per turn on rotary joints,
        m per count on prismatic ones, white noise on the position (rad), the velocity's source
        (``"true"``, ``"sensor"``, ``"diff"`` or ``"diff:HZ"``) and a sensor's noise (rad/s);
        each one value or one per joint.
    sensor_delay, noise_seed
        Ticks of measurement delay, and the seed of the noise.
    align_reference : bool, optional
        Whether the controller compares its measurement with the reference passed through the
        same velocity estimate and delay (:class:`rbfnn.Sensing`; None: yes).
    model_armature : float or list of float, optional
        Rotor inertia reflected to each joint that the user knows (from the motors' data
        sheets) and the URDF lacks, kg m^2: added to the arm itself, so that the plant, the
        controllers' model and their default gains all have it. None takes the profile's (the
        ``hobby`` profile declares its servos', 0.012), 0 none. ``armature`` below is rotor
        inertia in the plant only, unknown to the controllers.
    command_delay, slew, armature, no_load_speed
        What the plant receives (:class:`rbfnn.Actuation`): ticks of command delay, the
        torque's largest rate (N m/s), a rotor inertia in the plant only (kg m^2) and a motor's
        no-load speed (rad/s); each one value or one per joint.
    model : str, optional
        An identification file (``rbfnn identify --out``, :class:`rbfnn.identification.
        Identification`): its values go into the arm the controllers and their default gains
        see (:meth:`~rbfnn.identification.Identification.apply`). Its armature is each joint's
        whole rotor inertia there: it replaces ``model_armature`` and a profile's declared
        rotor, it is not added to them. Its Coulomb friction is the dry friction the
        controllers are told of (:attr:`rbfnn.Plant.dry_friction`). The plant keeps its own
        truth.
    identify : bool
        Identify the arm first, on this plant and loop (:func:`identify`: an excitation of
        :data:`~rbfnn.identification.EXCITATION_DURATION` s under PD, then the fit, links held
        at the URDF's values), and give the controllers the result as ``model`` would. The
        excitation is not counted in ``duration``, nor kept in the run's result.
    supervise : bool
        Run the controller under a :class:`~rbfnn.controllers.Supervisor`: position,
        velocity and tracking-error bounds on what it measures, and a safe law on a breach.
    floor, clearance, srdf, surroundings
        The reference's clearance check (:func:`rbfnn.trajectories.clearance.check_clearance`):
        the floor's height in the base frame, m, ``"auto"`` (the registry's rule) or None;
        the clearances to the floor and the surroundings and between checked pairs, m; an
        SRDF whose disabled pairs replace the generated matrix; a file of boxes and spheres.
    allow_collision : bool
        Run a reference that breaks the clearances, with a warning. Without it such a
        reference is a :class:`~rbfnn.errors.ParameterError` naming the time, the link or
        pair and the distance. It does not lift the joint limits.
    """

    robot: str = "ur5"
    lock_joints: list[str] | None = None
    inertia: str = "repair"
    controller: str = "rbfnn-o"
    params: dict[str, Any] = field(default_factory=dict)
    duration: float = 300.0
    rate: float = 1000.0
    substeps: int = 1
    integrator: str = "rk4"
    plant: str = "pinocchio"
    mjcf: str | None = None
    mujoco_integrator: str = "RK4"
    mujoco_timestep: float | None = None
    trajectory: str = "auto"
    frame: str | None = None
    center: list[float] | None = None
    radius: float | None = None
    orientation: str = "free"
    start: list[float] | None = None
    points: str | None = None
    speed: float | None = None
    cycle: float | None = None
    smoothing: float | None = None
    period: float = DEFAULT_PERIOD
    harmonics: int = DEFAULT_HARMONICS
    seed: int | None = None
    margin: float = 0.1
    amplitude: float = 1.0
    viscous: float | list[float] = 0.0
    coulomb: float | list[float] = 0.0
    payload: float = 0.0
    payload_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    nominal_scale: float = 1.0
    nominal_spread: float = 0.0
    nominal_seed: int = 0
    family: int = 0
    family_seed: int = 0
    model_armature: float | list[float] | None = None
    profile: str = "ideal"
    encoder_counts: float | list[float] | None = None
    encoder_resolution_m: float | list[float] | None = None
    position_noise: float | list[float] | None = None
    velocity: str | None = None
    velocity_noise: float | list[float] | None = None
    sensor_delay: int | None = None
    noise_seed: int | None = None
    align_reference: bool | None = None
    command_delay: int | None = None
    slew: float | list[float] | None = None
    armature: float | list[float] | None = None
    no_load_speed: float | list[float] | None = None
    model: str | None = None
    identify: bool = False
    supervise: bool = False
    floor: float | str | None = "auto"
    clearance: list[float] = field(default_factory=lambda: [0.02, 0.005])
    srdf: str | None = None
    surroundings: str | None = None
    allow_collision: bool = False

    def __post_init__(self) -> None:
        owner = "ExperimentConfig"
        self._check_clearance()
        check_positive_scalar(self.duration, "duration", owner)
        check_positive_scalar(self.rate, "rate", owner)
        check_int(self.substeps, "substeps", owner)
        check_choice(self.integrator, "integrator", owner, ("rk4", "euler"))
        check_choice(self.inertia, "inertia", owner, ("repair", "strict"))
        if not is_recorded(self.trajectory):
            check_choice(self.trajectory, "trajectory", owner, TRAJECTORIES)
        if self.cycle is not None:
            check_positive_scalar(self.cycle, "cycle", owner)
        check_choice(self.orientation, "orientation", owner, ("free", "hold"))
        if self.start is not None and not np.all(np.isfinite(np.asarray(self.start, float))):
            raise ParameterError(
                f"The 'start' parameter of {owner} must be finite joint coordinates. Got "
                f"{self.start!r} instead."
            )
        if self.speed is not None:
            check_positive_scalar(self.speed, "speed", owner)
        if (self.trajectory == "path") != (self.points is not None):
            raise ParameterError(
                f"The 'points' parameter of {owner} (a CSV of waypoints) goes with "
                f"trajectory='path', and that trajectory needs it. Got trajectory="
                f"{self.trajectory!r} and points={self.points!r}."
            )
        if self.smoothing is not None:
            check_positive_scalar(self.smoothing, "smoothing", owner, allow_zero=True)
        if self.radius is not None:
            check_positive_scalar(self.radius, "radius", owner)
        if self.center is not None:
            c = np.asarray(self.center, dtype=float)
            if c.shape != (3,) or not np.all(np.isfinite(c)):
                raise ParameterError(
                    f"The 'center' parameter of {owner} must be 3 finite numbers X,Y,Z in "
                    f"metres. Got {self.center!r} instead."
                )
        check_positive_scalar(self.period, "period", owner)
        check_int(self.harmonics, "harmonics", owner)
        if self.seed is not None:
            check_int(self.seed, "seed", owner, minimum=0)
        check_int(self.family, "family", owner, minimum=0)
        check_int(self.family_seed, "family_seed", owner, minimum=0)
        check_positive_scalar(self.amplitude, "amplitude", owner)
        check_positive_scalar(self.payload, "payload", owner, allow_zero=True)
        check_positive_scalar(self.nominal_scale, "nominal_scale", owner)
        if self.controller.lower() not in CONTROLLERS:
            raise ParameterError(
                f"The 'controller' parameter of ExperimentConfig must be one of "
                f"{', '.join(sorted(CONTROLLERS))}. Got {self.controller!r} instead."
            )
        if not isinstance(self.params, dict):
            raise ParameterError(
                "The 'params' parameter of ExperimentConfig must be a dict of controller "
                f"parameters. Got {self.params!r} instead."
            )
        self.loop()  # the profile and loop settings, checked now
        self._check_plant()
        self._check_model()
        locks = self.lock_joints
        if locks is not None and not (
            isinstance(locks, (list, tuple)) and all(isinstance(j, str) for j in locks)
        ):
            raise ParameterError(
                "The 'lock_joints' parameter of ExperimentConfig must be a list of joint names. "
                f"Got {locks!r} instead."
            )

    def _check_clearance(self) -> None:
        owner = "ExperimentConfig"
        if isinstance(self.floor, str):
            if self.floor != "auto":
                raise ParameterError(
                    f"The 'floor' parameter of {owner} must be a height in m (base frame), "
                    f"'auto' or None (no floor). Got {self.floor!r} instead."
                )
        elif self.floor is not None and not np.isfinite(float(self.floor)):
            raise ParameterError(
                f"The 'floor' parameter of {owner} must be a finite height in m. Got "
                f"{self.floor!r} instead."
            )
        c = np.asarray(self.clearance, dtype=float) if self.clearance is not None else None
        if c is None or c.shape != (2,) or not (np.isfinite(c).all() and (c >= 0).all()):
            raise ParameterError(
                f"The 'clearance' parameter of {owner} must be two distances >= 0 in m (to the "
                f"floor, between the arm's links). Got {self.clearance!r} instead."
            )
        if self.surroundings is not None:
            from rbfnn.trajectories.surroundings import load_surroundings

            load_surroundings(self.surroundings)  # its errors name the file
        if self.srdf is not None and not Path(self.srdf).is_file():
            raise ParameterError(
                f"The 'srdf' parameter of {owner} must be an SRDF file. Got {self.srdf!r}, "
                "which does not exist."
            )

    def _check_model(self) -> None:
        """``model`` a readable identification file, ``identify`` a flag, not both."""
        from .validation import check_flag

        check_flag(self.identify, "identify", "ExperimentConfig")
        if self.model is None:
            return
        if not isinstance(self.model, str):
            raise ParameterError(
                "The 'model' parameter of ExperimentConfig must be the path of an "
                f"identification file (rbfnn identify --out). Got {self.model!r} instead."
            )
        if self.identify:
            raise ParameterError(
                "The 'model' and 'identify' settings of ExperimentConfig both give the "
                "controllers an identified arm; expected one of them. Got model="
                f"{self.model!r} with identify=True."
            )
        from .identification import Identification

        Identification.load(self.model)  # a bad file fails here, before any run

    def _check_plant(self) -> None:
        """The engine and its settings; MuJoCo's are refused for the Pinocchio plant."""
        owner = "ExperimentConfig"
        check_choice(self.plant, "plant", owner, ENGINES)
        if self.plant == "pinocchio":
            for name, unset in (("mjcf", None), ("mujoco_integrator", "RK4"),
                                ("mujoco_timestep", None)):  # fmt: skip
                if getattr(self, name) != unset:
                    raise ParameterError(
                        f"The '{name}' setting of ExperimentConfig sets the MuJoCo plant; it "
                        "needs plant='mujoco'. Got plant='pinocchio' instead."
                    )
            return
        from .engine.mujoco_plant import integrator_name, require_mujoco

        require_mujoco()
        integrator_name(self.mujoco_integrator, owner)
        if self.mujoco_timestep is not None:
            check_positive_scalar(self.mujoco_timestep, "mujoco_timestep", owner)
            mujoco_steps(self.mujoco_timestep, self.control_dt, self.substeps, owner, "setting")
        if self.integrator != "rk4":
            raise ParameterError(
                "The 'integrator' setting of ExperimentConfig is the Pinocchio plant's; the "
                "MuJoCo plant integrates with its 'mujoco_integrator'. Got "
                f"integrator={self.integrator!r} with plant='mujoco' instead."
            )
        if self.mjcf is not None and self.payload > 0:
            raise ParameterError(
                "The 'payload' setting of ExperimentConfig adds a mass to the URDF's plant; a "
                "user's MJCF is the plant as it is written (add the payload to the file). Got "
                f"payload={self.payload:g} with mjcf={self.mjcf!r} instead."
            )

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate

    def loop(self) -> tuple[Sensing | None, Actuation | None]:
        """The run's sensing and actuation: the profile with the settings given beside it
        (:func:`rbfnn.engine.profiles.loop_links`); None where it is ideal."""
        keys = (*SENSING_KEYS, *ACTUATION_KEYS)
        return loop_links(self.profile, **{k: getattr(self, k) for k in keys})

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (see :meth:`from_dict`)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ExperimentConfig:
        """Build from a dict such as :meth:`to_dict` returns; unknown keys are an error."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ParameterError(
                f"ExperimentConfig has no setting(s) {unknown}; known settings: {sorted(known)}."
            )
        return cls(**d)

    def replace(self, **changes: Any) -> ExperimentConfig:
        """A copy with some settings changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)


@dataclass
class Experiment:
    """The objects of one run, built by :func:`build`.

    Attributes
    ----------
    config : ExperimentConfig
    robot : Robot
        The robot the controllers are set up with: as its URDF describes it (with any declared
        rotor, ``model_armature``), or with the values of ``model`` or ``identify`` in it.
    trajectory : PeriodicTrajectory
    plant : Plant
        What is simulated: the arm as its URDF describes it, with the declared rotor, the
        payload and the friction, by Pinocchio or MuJoCo; never the identified values.
    nominal : Robot
        The model given to model-based controllers (``robot`` unless perturbed).
    controller : Controller
    sensing : Sensing or None
        What the controller measures (None: the exact state).
    actuation : Actuation or None
        What the plant receives (None: the command as it is).
    identified : Identification or None
        What ``model`` or ``identify`` put in ``robot`` (None: neither).
    seed : int or None
        The seed of a Fourier or quasi-periodic reference (the checked default's, where
        ``config.seed`` is None); None for another kind.
    reference_clearance : Clearance or None
        The check :func:`build` made of ``trajectory`` (None: none made).
    """

    config: ExperimentConfig
    robot: Robot
    trajectory: PeriodicTrajectory
    plant: Plant
    nominal: Robot
    controller: Controller
    sensing: Sensing | None = None
    actuation: Actuation | None = None
    identified: Identification | None = None
    seed: int | None = None
    reference_clearance: Any = None

    @property
    def window(self) -> float:
        """The metrics window: the reference's (its last period; for one that never repeats,
        five periods of its slowest component), or the whole run if shorter, s."""
        return min(self.trajectory.window, self.config.duration)

    def run(
        self,
        *,
        progress: bool | str | Callable[[float], Any] = False,
        callback: Callable[[float, np.ndarray, np.ndarray], Any] | None = None,
        callback_dt: float = 0.01,
        on_divergence: str = "raise",
        callback_every: int = DEPRECATED,
    ) -> Result:
        """Simulate (see :func:`rbfnn.simulate`); the controller is set up afresh.

        Parameters
        ----------
        progress : bool, str or callable
            As in :func:`rbfnn.simulate`.
        callback : callable, optional
            ``callback(t, q, q_des)`` every ``callback_dt`` (e.g. a live viewer).
        callback_dt : float
            Seconds of simulated time between callbacks, as in :func:`rbfnn.simulate`.
        on_divergence : {"raise", "return"}
            As in :func:`rbfnn.simulate`.
        callback_every : int, deprecated
            Ticks between callbacks; use ``callback_dt``.

        Returns
        -------
        Result
            Its ``meta["experiment"]`` holds :meth:`ExperimentConfig.to_dict`, as does the
            partial result of a :class:`~rbfnn.errors.SimulationInterrupted` it raises.
        """
        c = self.config
        if callback_every is not DEPRECATED:
            note = " (s of simulated time; callback_every=k is callback_dt=k * control_dt)"
            ticks = renamed("Experiment.run", "callback_every", callback_every, "callback_dt",
                            callback_dt, 0.01, note=note)  # fmt: skip
            callback_dt = check_int(ticks, "callback_every", "Experiment.run") * c.control_dt
        try:
            res = simulate(
                self.robot,
                self.controller,
                self.trajectory,
                c.duration,
                control_dt=c.control_dt,
                substeps=c.substeps,
                integrator=c.integrator,
                plant=self.plant,
                sensing=self.sensing,
                actuation=self.actuation,
                progress=progress,
                callback=callback,
                callback_dt=callback_dt,
                on_divergence=on_divergence,
            )
        except SimulationInterrupted as exc:  # the ticks it keeps say what they ran, too
            exc.result.meta["experiment"] = c.to_dict()
            raise
        res.meta["experiment"] = c.to_dict()
        return res

    def metrics_window(self, result: Result) -> tuple[float, bool]:
        """The window the metrics of ``result`` cover, and whether it holds a whole period.

        Returns
        -------
        span : float
            The metrics use the samples with ``t >= t[-1] - span``, s: :attr:`window`, or for a
            run (or the part of it done) shorter than that, ``t[-1] - t[0]`` (every sample).
            0 for a result with no sample.
        full : bool
            Whether those samples cover every phase of one period of the reference (False:
            the run, or what of it was done, is shorter).
        """
        if not len(result):
            return 0.0, False
        t_end = float(result.t[-1])
        span = self.window if t_end >= self.window else t_end - float(result.t[0])
        # ``span / dt + 1`` samples, a whole period when they are ``period / dt`` or more.
        return span, span >= self.trajectory.period - 1.5 * self.config.control_dt

    def metrics(self, result: Result) -> dict[str, list[float]]:
        """MATE, MAAE and RMS per joint over :meth:`metrics_window` of ``result``."""
        span, _ = self.metrics_window(result)
        return result.metrics(window=span or None)

    def tool_error(self, result: Result) -> float | None:
        """The tool's largest distance from its path over :meth:`metrics_window`, m.

        Forward kinematics of the true joint state against the tool path of the reference
        (:class:`rbfnn.trajectories.toolpath.ToolReference`); None for a joint-space reference
        or an empty result.
        """
        from rbfnn.trajectories.toolpath import ToolReference, frame_positions

        if not isinstance(self.trajectory, ToolReference) or not len(result):
            return None
        span, _ = self.metrics_window(result)
        keep = result.t >= result.t[-1] - span - 1e-12
        angles = self.robot.angles(result.q[keep])
        tool = frame_positions(self.robot, angles, self.trajectory.frame)
        return float(np.max(np.linalg.norm(tool - self.trajectory.path.position(result.t[keep]),
                                           axis=1)))  # fmt: skip

    @property
    def step(self) -> float:
        """The span of one entry of ``MATE_by_period``: the period, or for a reference that
        never repeats its metrics window, s."""
        return self.trajectory.period if self.trajectory.repeats else self.trajectory.window

    def clearance(self, result: Result | None = None) -> dict[str, Any]:
        """How close the reference, and the path the arm took in ``result``, come to the floor
        and to the arm itself (:mod:`rbfnn.trajectories.clearance`, with the configuration's
        ``floor``, ``clearance`` and ``srdf``): ``{"reference": ..., "path": ...}``, each a
        :meth:`~rbfnn.trajectories.clearance.Clearance.to_dict` (``"path"``: None without a
        result)."""
        from rbfnn.trajectories.clearance import check_clearance, path_clearance

        kw = clearance_setup(self.config, self.robot)
        ref = self.reference_clearance
        if ref is None or not ref.ok:
            # A check that stopped at its first failure, or none: the whole period's.
            ref = check_clearance(self.robot, self.trajectory, **kw)
        path = None
        if result is not None and len(result):
            path = path_clearance(self.robot, result.t, result.q, result.v, **kw).to_dict()
        return {"reference": ref.to_dict(), "path": path, "pairs": kw["acm"].source}

    def clearance_doc(self, result: Result | None = None) -> dict[str, Any]:
        """:meth:`clearance`, or ``{"reference": None, "path": None, "error": ...}`` where the
        arm's geometry cannot be checked (its message)."""
        from .errors import RbfnnError

        try:
            return self.clearance(result)
        except RbfnnError as exc:
            return {"reference": None, "path": None, "error": str(exc)}

    def metrics_doc(self, result: Result) -> dict[str, Any]:
        """``{"robot", "controller", "nv", "MATE", "MAAE", "RMS"}`` over the last period, with
        ``"MATE_by_period"`` (per joint, each full period, :func:`rbfnn.metrics.mate_by_period`;
        windows of :attr:`step` for a reference that never repeats), ``"period_s"`` and
        ``"trend"`` (:func:`rbfnn.metrics.trend`); on a tool path also ``"tool_error_mm"``
        (:meth:`tool_error`) and ``"reference_path_error_mm"`` (the reference's own distance
        from the path)."""
        from .metrics import mate_by_period, trend

        m = self.metrics(result)
        by = mate_by_period(result.t, result.e, self.step)
        verdict = trend(by)
        doc = {
            "robot": self.robot.name,
            "controller": self.config.controller,
            "nv": self.robot.nv,
            "MATE": m["MATE"],
            "MAAE": m["MAAE"],
            "RMS": m["RMS"],
            "period_s": self.step,
            "MATE_by_period": by,
            "trend": {
                "state": verdict.state,
                "drifting_joints": [self.robot.velocity_joint(i) for i in verdict.drifting],
            },
        }
        tool = self.tool_error(result)
        if tool is not None:
            doc["tool_error_mm"] = tool * 1e3
            doc["reference_path_error_mm"] = self.trajectory.path_error * 1e3
        return doc


def build_robot(config: ExperimentConfig) -> Robot:
    """The nominal robot of ``config`` (:func:`rbfnn.robots.load`)."""
    from rbfnn.robots import load

    kwargs: dict[str, Any] = {"inertia": config.inertia}
    if config.lock_joints is not None:
        kwargs["lock_joints"] = list(config.lock_joints)
    robot = load(config.robot, **kwargs)
    armature = config.model_armature
    if armature is None:  # the profile's servos, if it declares them
        armature = profile_model_armature(config.profile)
    if armature is None:
        return robot
    from rbfnn.robots import with_armature

    from .validation import as_gain

    known = as_gain(armature, "model_armature", "ExperimentConfig", robot.nv,
                    allow_zero=True)  # fmt: skip
    return with_armature(robot, known)


@dataclass(frozen=True)
class Reference:
    """The reference of a configuration, as :func:`build_reference` found it.

    Attributes
    ----------
    trajectory : PeriodicTrajectory
    seed : int or None
        The generator's seed of a Fourier or quasi-periodic reference (None: another kind).
    clearance : Clearance or None
        The clearance check of the reference (None: the arm's geometry could not be read;
        the run's ``clearance`` record then says why).
    """

    trajectory: PeriodicTrajectory
    seed: int | None
    clearance: Any


def clearance_setup(config: ExperimentConfig, robot: Robot) -> dict[str, Any]:
    """The keyword arguments of :func:`rbfnn.trajectories.clearance.check_clearance` that
    ``config`` sets on ``robot``: its floor and clearances, the arm's collision geometry and
    allowed-collision matrix (its SRDF where given), and its surroundings."""
    from rbfnn.robots.collision_cache import clearance_model
    from rbfnn.trajectories.surroundings import load_surroundings

    clear = (float(config.clearance[0]), float(config.clearance[1]))
    geom, acm = clearance_model(robot, clearance=clear[1], srdf=config.srdf)
    cell = load_surroundings(config.surroundings) if config.surroundings else None
    return {"floor": config.floor, "clearance": clear, "geometry": geom, "acm": acm,
            "surroundings": cell}  # fmt: skip


def build_trajectory(config: ExperimentConfig, robot: Robot) -> PeriodicTrajectory:
    """The reference of ``config`` for ``robot`` (:func:`build_reference`)."""
    return build_reference(config, robot).trajectory


def build_reference(config: ExperimentConfig, robot: Robot) -> Reference:
    """The reference of ``config`` for ``robot`` (see :data:`TRAJECTORIES`), checked against
    the floor, the surroundings and the arm itself.

    - The Fourier reference with no ``seed`` is the checked default
      (:func:`rbfnn.trajectories.checked_reference`): the first seed from 0 whose reference,
      about the best conditioned of the centres that stand clear, keeps the clearances. On an
      arm where none of them does, it is seed 0's reference, with a warning that names its
      closest approach.
    - A quasi-periodic reference with no ``seed`` is centred as the checked Fourier default
      is, and is the first member, from seed 0, that keeps them (at most
      :data:`~rbfnn.trajectories.checked.SEEDS`).
    - A tool path with no ``start`` starts from the most manipulable of the start
      configurations that stand clear whose path keeps the clearances, where one does.
    - Every reference (a given seed, the paper's, a tool path, waypoints, a recorded file) is
      then checked as it is (:func:`rbfnn.trajectories.clearance.check_clearance`); one
      that breaks the clearances is a :class:`~rbfnn.errors.ParameterError` naming the time,
      the link or pair and the distance, or with ``config.allow_collision`` a warning.

    Raises
    ------
    rbfnn.errors.ParameterError
        A reference that breaks its limits, or its clearances without ``allow_collision``.
    """
    from .errors import RbfnnError

    kind = config.trajectory
    if kind == "auto":
        kind = "paper" if robot.name == "paper_2dof" else "fourier"
    seeded = kind in ("fourier", "quasiperiodic")
    seed = (0 if config.seed is None else config.seed) if seeded else None
    try:
        kw = clearance_setup(config, robot)
    except RbfnnError as exc:  # no geometry to check: the run records why
        warnings.warn(f"{robot.name}: the reference's clearance is not checked: {exc}",
                      stacklevel=2)  # fmt: skip
        return Reference(_trajectory(config, robot, kind, seed), seed, None)
    if kind == "fourier" and config.seed is None:
        from rbfnn.trajectories.checked import checked_reference

        try:
            ck = checked_reference(robot, period=config.period, harmonics=config.harmonics,
                                   margin=config.margin, max_amplitude=config.amplitude,
                                   **kw)  # fmt: skip
            return Reference(ck.trajectory, ck.seed, ck.clearance)
        except ParameterError as exc:
            warnings.warn(f"{exc} The default reference is seed 0's, which does not keep them.",
                          stacklevel=2)  # fmt: skip
            traj = _trajectory(config, robot, kind, 0)
            return Reference(traj, 0, _check(robot, traj, kw))
    if kind == "quasiperiodic" and config.seed is None:
        from rbfnn.trajectories.checked import SEEDS, checked_reference

        # About the centre of the family's checked Fourier reference, where it has one: the
        # first member from seed 0 that keeps the clearances, else seed 0's (refused below).
        try:
            center = checked_reference(robot, period=config.period, harmonics=config.harmonics,
                                       margin=config.margin, max_amplitude=config.amplitude,
                                       **kw).trajectory.offset  # fmt: skip
        except ParameterError:
            center = "conditioned"
        # On the polytopes, and where no member keeps clear, with near pairs on the meshes.
        for meshes in ("never", "always"):
            for s in range(SEEDS):
                traj = reference_of(config, robot, s, kind, center)
                clear = _check(robot, traj, kw, meshes)
                if clear.ok:
                    return Reference(traj, s, clear)
        seed = 0
    if kind in TOOL_PATHS and config.start is None:
        # The default start: the most manipulable whose path keeps the clearances, on the
        # polytopes, and where none does, with near pairs on the meshes.
        passed: list[bool] = []

        def accept(meshes: str):
            def ok(ref) -> bool:
                passed.append(_check(robot, ref, kw, meshes).ok)
                return passed[-1]

            return ok

        traj = tool_path_reference(config, robot, accept("never"),
                                   _clear_starts(config, robot, kw, "never"))  # fmt: skip
        if not any(passed):
            traj = tool_path_reference(config, robot, accept("always"),
                                       _clear_starts(config, robot, kw, "always"))  # fmt: skip
    else:
        traj = _trajectory(config, robot, kind, seed)
    return Reference(traj, seed, check_reference(config, robot, traj, kw,
                                                 _describe(config, kind, seed)))  # fmt: skip


def check_reference(
    config: ExperimentConfig,
    robot: Robot,
    trajectory: PeriodicTrajectory,
    setup: dict[str, Any] | None = None,
    what: str = "the reference",
):
    """The clearance check of ``trajectory`` with the settings of ``config``.

    Parameters
    ----------
    config : ExperimentConfig
        Its ``floor``, ``clearance``, ``srdf``, ``surroundings`` and ``allow_collision``.
    robot : Robot
    trajectory : PeriodicTrajectory
    setup : dict, optional
        :func:`clearance_setup` of ``config`` and ``robot``, already read.
    what : str
        The reference in a few words, for the error.

    Returns
    -------
    Clearance
        Up to the first sample that breaks a clearance
        (:func:`rbfnn.trajectories.clearance.check_clearance` with ``stop``).

    Raises
    ------
    rbfnn.errors.ParameterError
        The reference breaks a clearance and ``config.allow_collision`` is False: one line
        with the time, the link or pair, and the distance. With it, a warning says the same.
    """
    kw = clearance_setup(config, robot) if setup is None else setup
    clear = _check(robot, trajectory, kw)
    problem = clear.failure()
    if problem is not None:
        if not config.allow_collision:
            raise ParameterError(
                f"{robot.name}: {what} breaks its clearance: {problem}. Give "
                "--allow-collision (allow_collision=True) to run it anyway."
            )
        warnings.warn(f"{robot.name}: {what} breaks its clearance: {problem}; it runs "
                      "(allow_collision).", stacklevel=3)  # fmt: skip
    return clear


def _check(robot: Robot, traj: PeriodicTrajectory, kw: dict[str, Any], meshes: str = "auto"):
    from rbfnn.trajectories.clearance import check_clearance

    return check_clearance(robot, traj, stop=True, meshes=meshes, **kw)


def _describe(config: ExperimentConfig, kind: str, seed: int | None) -> str:
    """The reference of ``config`` in a few words, for its errors."""
    if kind == "fourier":
        return f"the Fourier reference of seed {seed}"
    if kind == "quasiperiodic":
        return f"the quasi-periodic reference of seed {seed}"
    if kind == "paper":
        return "the paper's reference"
    if kind == "path":
        return f"the waypoint cycle of {config.points}"
    if kind in TOOL_PATHS:
        return f"the tool path {kind!r}"
    return f"the recorded reference {kind}"


def _trajectory(
    config: ExperimentConfig, robot: Robot, kind: str, seed: int | None
) -> PeriodicTrajectory:
    """The reference of ``kind`` (``"auto"`` resolved), with ``seed`` for the random kinds."""
    from rbfnn.trajectories import paper_trajectory

    if kind == "paper":
        if robot.nv != 2:
            raise ParameterError(
                f"The paper's reference has 2 joints but {robot.name!r} has nv = {robot.nv}; "
                "use trajectory 'fourier'."
            )
        return paper_trajectory()
    if kind in TOOL_PATHS:
        return tool_path_reference(config, robot)
    if kind == "path":
        from rbfnn.trajectories.waypoints import waypoint_reference

        ref = waypoint_reference(robot, config.points, period=config.period,
                                 speed=config.speed, frame=config.frame)  # fmt: skip
    elif is_recorded(kind):
        from rbfnn.trajectories.recorded import RecordedTrajectory

        ref = RecordedTrajectory.from_file(
            kind, robot, period=config.cycle, smoothing=config.smoothing
        )
    else:
        return reference_of(config, robot, seed, kind)
    from rbfnn.trajectories import check_limits

    check_limits(ref, robot, margin=config.margin)  # a user's samples or waypoints
    return ref


def is_recorded(trajectory: str) -> bool:
    """Whether a ``trajectory`` setting names a file of recorded samples (``.csv``, ``.npy``)."""
    return isinstance(trajectory, str) and trajectory.lower().endswith(RECORDED_SUFFIXES)


def tool_path_reference(
    config: ExperimentConfig,
    robot: Robot,
    accept: Callable[[Any], bool] | None = None,
    starts: np.ndarray | None = None,
) -> PeriodicTrajectory:
    """The joint reference of the tool path of ``config`` (its shape, frame, centre, radius and
    period), checked against the arm's limits with ``config.margin``; with no ``start``, from
    the first of ``starts`` (default: the most manipulable start configurations) whose
    reference ``accept`` takes, where one does
    (:func:`rbfnn.trajectories.toolpath.path_reference`)."""
    from rbfnn.trajectories.toolpath import path_reference

    return path_reference(robot, config.trajectory, config.radius, config.period,
                          frame=config.frame, center=config.center,
                          orientation=config.orientation, q0=config.start,
                          margin=config.margin, accept=accept, starts=starts)  # fmt: skip


def _clear_starts(
    config: ExperimentConfig, robot: Robot, kw: dict[str, Any], meshes: str
) -> np.ndarray:
    """The tool path's candidate starts, the most manipulable first, that keep both clearances
    standing still (the check's ``meshes``): on the polytopes, the first
    :data:`~rbfnn.trajectories.toolpath.START_TRIES` of them; with the meshes, every one (the
    second try, where the first found none). Where none does, the first candidates as they
    are."""
    from rbfnn.trajectories.checked import standing_clear
    from rbfnn.trajectories.toolpath import START_TRIES, start_configurations

    cands = start_configurations(robot, config.frame, orientation=config.orientation)
    clear = cands[standing_clear(robot, cands, meshes=meshes, **kw)]
    if not len(clear):
        return cands[:START_TRIES]
    return clear[:START_TRIES] if meshes == "never" else clear


def reference_of(
    config: ExperimentConfig,
    robot: Robot,
    seed: int,
    kind: str = "fourier",
    center: Any = "conditioned",
) -> PeriodicTrajectory:
    """The random reference of kind ``kind`` with the settings of ``config`` and ``seed``, about
    ``center`` (the generators' ``center``)."""
    from rbfnn.trajectories import FourierTrajectory, QuasiPeriodicTrajectory
    from rbfnn.trajectories.quasiperiodic import DEFAULT_SPAN

    if kind == "quasiperiodic":
        return QuasiPeriodicTrajectory.random(
            robot,
            seed,
            family=config.family_seed,
            base_period=config.period,
            harmonics=config.harmonics,
            span=max(DEFAULT_SPAN, config.duration),
            margin=config.margin,
            max_amplitude=config.amplitude,
            center=center,
        )
    return FourierTrajectory.random(
        robot,
        period=config.period,
        harmonics=config.harmonics,
        seed=seed,
        margin=config.margin,
        max_amplitude=config.amplitude,
        center=center,
    )


def build_plant(config: ExperimentConfig, robot: Robot) -> Plant:
    """The simulated arm: ``robot`` plus the payload and friction of ``config``, integrated by
    the engine of ``config.plant`` (a MuJoCo plant on ``config.mjcf`` when given)."""
    from rbfnn.robots import with_payload

    arm = robot
    if config.payload > 0:
        arm = with_payload(robot, config.payload, offset=config.payload_offset)
    if config.plant == "pinocchio":
        return Plant(arm, viscous=config.viscous, coulomb=config.coulomb)
    return Plant(
        arm,
        viscous=config.viscous,
        coulomb=config.coulomb,
        engine="mujoco",
        mjcf=config.mjcf,
        mujoco_integrator=config.mujoco_integrator,
        mujoco_timestep=config.mujoco_timestep,
    )


def build_nominal(config: ExperimentConfig, robot: Robot) -> Robot:
    """The model-based controllers' model: ``robot``, or its perturbed copy."""
    if config.nominal_scale == 1.0 and config.nominal_spread == 0.0:
        return robot
    from rbfnn.robots import perturbed

    return perturbed(
        robot, config.nominal_scale, spread=config.nominal_spread, seed=config.nominal_seed
    )


def build_controller(config: ExperimentConfig, nominal: Robot) -> Controller:
    """The controller of ``config``; model-based ones get ``nominal`` as their model."""
    name = config.controller.lower()
    params = dict(config.params)
    factory = CONTROLLERS[name]
    try:
        takes_model = "model" in inspect.signature(factory).parameters
    except (TypeError, ValueError):  # a factory without an inspectable signature
        takes_model = False
    if takes_model and "model" not in params:
        params["model"] = nominal
    ctrl = make_controller(name, **params)
    if config.supervise:
        from .controllers import Supervisor

        return Supervisor(ctrl)
    return ctrl


def build(
    config: ExperimentConfig,
    *,
    robot: Robot | None = None,
    trajectory: PeriodicTrajectory | None = None,
    identified: Identification | None = None,
    checked: bool = False,
) -> Experiment:
    """Robot, reference, plant, nominal model and controller of ``config``.

    The reference and the plant are built on the arm as declared (:func:`build_robot`); the
    controllers get that arm with the values of ``config.model`` or ``config.identify`` in it
    (:meth:`~rbfnn.identification.Identification.apply`), so that the same reference is
    tracked with or without them.

    Parameters
    ----------
    config : ExperimentConfig
    robot, trajectory : optional
        Already built for this configuration (runs that share them, e.g. a sweep's batch).
        A given ``trajectory`` is checked against the clearances as a built one is
        (:func:`check_reference`), unless ``checked``.
    identified : Identification, optional
        With ``config.identify``: its result, already found (:func:`identify`); default:
        found here.
    checked : bool
        ``trajectory`` came from :func:`build_trajectory` of this configuration, already
        checked.

    Raises
    ------
    rbfnn.errors.RbfnnError
        Unknown robot or controller, a bad parameter, a reference that cannot fit the limits,
        an identification file of another arm.
    """
    robot = build_robot(config) if robot is None else robot
    clear = None
    if trajectory is None:
        ref = build_reference(config, robot)
        trajectory, seed, clear = ref.trajectory, ref.seed, ref.clearance
    else:
        seed = config.seed
        if not checked:
            clear = check_reference(config, robot, trajectory, what="the given reference")
    plant = build_plant(config, robot)
    if config.model is not None:
        from .identification import Identification

        identified = Identification.load(config.model, robot)
    elif config.identify and identified is None:
        identified = identify(config, robot=robot).identification
    elif not config.identify:
        identified = None
    arm = robot if identified is None else identified.apply(robot)
    if identified is not None:
        # What the controllers may know of dry friction: the identified, where the data tell
        # it from none (excited, and above three of its standard deviations).
        c, std = identified.coulomb, np.nan_to_num(identified.coulomb_std, nan=np.inf)
        plant.known_coulomb = np.where(identified.excited["coulomb"] & (c > 3.0 * std), c, 0.0)
    nominal = build_nominal(config, arm)
    if config.family:
        # A quasi-periodic family's members share its centre (the run's reference's).
        center = trajectory.offset if config.trajectory == "quasiperiodic" else "conditioned"
        setup = config.replace(params=family_params(config, robot, seed, center))
    else:
        setup = config
    controller = build_controller(setup, nominal)
    sensing, actuation = config.loop()
    return Experiment(config, arm, trajectory, plant, nominal, controller, sensing, actuation,
                      identified, seed, clear)  # fmt: skip


@dataclass
class Identified:
    """What :func:`identify` found, and the runs it found it on.

    Attributes
    ----------
    identification : Identification
    excitation : rbfnn.identification.closed_loop.Excitation
        The probe's and the main run's results, their samples, gains and models.
    trajectory : rbfnn.trajectories.FourierTrajectory
        The excitation.
    """

    identification: Identification
    excitation: Any
    trajectory: PeriodicTrajectory


def identify(
    config: ExperimentConfig,
    *,
    robot: Robot | None = None,
    duration: float | None = None,
    links: bool = False,
    cutoff: float | str = "auto",
    period: float | None = None,
    harmonics: int | None = None,
    progress: bool | str = False,
) -> Identified:
    """Identify the arm of ``config`` on its plant and loop: excite it in closed loop, fit.

    The arm as declared (:func:`build_robot`: the URDF and any declared rotor, the prior of
    the fit) runs :func:`rbfnn.identification.excitation_reference` (an optimized Fourier
    series within its limits, seeded by ``config.seed``, with ``config.margin`` and
    ``config.amplitude``) under PD with the default gains, on the plant of
    :func:`build_plant` and the loop of :meth:`ExperimentConfig.loop`: the same plant, rate,
    integrator, sensing and actuation as the run of ``config`` (:func:`rbfnn.identification.
    closed_loop.run_excitation`: a probe period, then the rest). Its controller, reference,
    duration, ``model`` and ``identify`` settings play no part. The commanded torques and the
    measured positions are then fitted (:func:`rbfnn.identification.fit`).

    Parameters
    ----------
    config : ExperimentConfig
    robot : Robot, optional
        :func:`build_robot` of ``config``, already built.
    duration : float, optional
        Seconds of excitation (default :data:`~rbfnn.identification.EXCITATION_DURATION`).
    links : bool
        Fit the link parameters too (see :func:`rbfnn.identification.fit`).
    cutoff : float or "auto"
        The data's filter cutoff, Hz.
    period, harmonics : optional
        The excitation's period, s, and harmonics (default
        :data:`~rbfnn.identification.EXCITATION_PERIOD` and ``EXCITATION_HARMONICS``).
    progress : bool or str
        Progress bars of the excitation's runs.

    Returns
    -------
    Identified

    Raises
    ------
    rbfnn.errors.ParameterError
        An excitation that diverged or left the arm's position limits.
    """
    from .identification import (
        EXCITATION_DURATION,
        EXCITATION_HARMONICS,
        EXCITATION_PERIOD,
        excitation_reference,
        fit,
    )
    from .identification.closed_loop import run_excitation

    robot = build_robot(config) if robot is None else robot
    duration = EXCITATION_DURATION if duration is None else duration
    check_positive_scalar(duration, "duration", "identify")
    plant = build_plant(config, robot)
    sensing, actuation = config.loop()
    traj = excitation_reference(
        robot,
        period=EXCITATION_PERIOD if period is None else period,
        harmonics=EXCITATION_HARMONICS if harmonics is None else harmonics,
        seed=config.seed or 0,
        links=links,
        margin=config.margin,
        amplitude=config.amplitude,
        coulomb_eps=plant.coulomb_eps,
    )
    exc = run_excitation(robot, plant, traj, duration, control_dt=config.control_dt,
                         substeps=config.substeps, integrator=config.integrator,
                         sensing=sensing, actuation=actuation, cutoff=cutoff,
                         progress=progress)  # fmt: skip
    ident = fit(robot, exc.data, links=links, coulomb_eps=plant.coulomb_eps)
    ident.source.update(
        kind="excitation",
        arm=robot.name,
        duration_s=duration,
        profile=config.profile,
        plant=config.plant,
        rate_hz=config.rate,
        excitation=repr(traj),
        seed=config.seed or 0,
    )
    return Identified(ident, exc, traj)


def family_params(
    config: ExperimentConfig, robot: Robot, seed: int | None = None, center: Any = "conditioned"
) -> dict[str, Any]:
    """``config.params`` with the nodes an RBFNN places on ``config.family`` other members of
    its reference's family (see :class:`ExperimentConfig`): seeds ``seed + 1 ..`` (default
    ``config.seed``, or 0), about ``center`` (the generators')."""
    from .nodes import family_centers

    name = config.controller.lower()
    params = dict(config.params)
    if name not in ("rbfnn-o", "rbfnn-l", "rbfnn"):
        raise ParameterError(
            f"The 'family' setting of ExperimentConfig places an RBFNN's nodes; the controller "
            f"{config.controller!r} has none."
        )
    kind = "quasiperiodic" if config.trajectory == "quasiperiodic" else "fourier"
    base = (config.seed or 0) if seed is None else seed
    members = [
        reference_of(config, robot, base + k, kind, center) for k in range(1, config.family + 1)
    ]
    scheme = "lattice" if name == "rbfnn-l" or params.get("centers") == "lattice" else "kmeans"
    params["centers"] = family_centers(
        members,
        int(params.get("m", DEFAULT_M)),
        config.control_dt,
        scheme=scheme,
        seed=int(params.get("seed", 0)),
    ).tolist()
    return params
