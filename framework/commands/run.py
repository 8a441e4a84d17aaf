"""``rbfnn run``: one closed-loop experiment on any arm.

``rbfnn run --robot ur5 --controller rbfnn-o --duration 300 --out DIR`` builds the experiment
from the options (:mod:`rbfnn.experiment`), runs it with a progress bar, prints the per-joint
metrics of the last period and writes ``DIR/result.npz`` (:class:`rbfnn.Result`),
``DIR/metrics.json`` (``{"robot", "controller", "nv", "MATE", "MAAE", "RMS",
"MATE_by_period", "trend"}``, see :meth:`rbfnn.experiment.Experiment.metrics_doc`),
``DIR/run.json`` (the configuration, status and timing) and, for an RBFNN, ``DIR/weights.npz``
(what it learned, :class:`rbfnn.Knowledge`; ``--weights`` starts another run from it). With
``--identify`` it first identifies the arm on the same plant and loop and writes
``DIR/identified.json`` (:func:`rbfnn.experiment.identify`); ``--model FILE`` takes such a file.

The work is split so that more outputs are a few lines each: :func:`add_arguments` (options),
:func:`config_from_args`, :func:`execute` (run, save; returns a :class:`RunOutcome` with the
experiment and result at hand, and takes a simulation ``callback``) and :func:`report`
(printing). :func:`add_reference_arguments` and :func:`reference_changes` are the options that
choose the arm and its reference, shared with ``rbfnn nodes`` so that the same options give the
same reference there. :func:`add_arm_arguments`, :func:`add_plant_arguments`,
:func:`add_loop_arguments` and :func:`arm_changes` / :func:`loop_changes` are the options of
the arm, its plant and its loop, shared with ``rbfnn identify``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .args import (
    clearance_changes,
    clearance_pair,
    float_list,
    fraction,
    name_list,
    nonnegative_float,
    nonnegative_float_list,
    nonnegative_int,
    point,
    positive_float,
    positive_float_list,
    positive_int,
)

if TYPE_CHECKING:
    from ..experiment import Experiment, ExperimentConfig
    from ..result import Result

__all__ = [
    "register",
    "add_arguments",
    "add_reference_arguments",
    "reference_changes",
    "add_arm_arguments",
    "add_plant_arguments",
    "add_loop_arguments",
    "arm_changes",
    "loop_changes",
    "config_from_args",
    "execute",
    "report",
    "run",
    "RunOutcome",
    "output_dir",
    "print_identification",
]


def register(sub: argparse._SubParsersAction) -> None:
    pp = sub.add_parser(
        "run",
        help="run one closed-loop experiment on any arm and write its result and metrics",
        description="Simulate one controller tracking a periodic reference on an arm: the "
        "paper's reference on the paper arm, a random Fourier series within the limits "
        "elsewhere. Friction and a payload can be added to the plant only (unknown "
        "dynamics), and the model-based controllers' nominal model can be perturbed.",
    )
    add_arguments(pp)
    from . import viewer

    viewer.add_arguments(pp)
    pp.set_defaults(func=run)


def _param(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` with a JSON value (``m=20``, ``K1=[5,5]``), a comma list of numbers
    (``K1=5,-1``, as the other options take lists) or a plain string."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        parsed = json.loads(value)
    except json.JSONDecodeError:
        parsed = value
        if "," in value:
            try:
                parsed = [json.loads(p) for p in value.split(",")]
            except json.JSONDecodeError:
                parsed = value
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in parsed):
                parsed = value  # not a list of numbers: the string itself
    return name.strip(), parsed


def _controller(text: str) -> str:
    """argparse type: a controller registry name, case-insensitive."""
    return text.lower()


def add_reference_arguments(
    pp,
    *,
    rate_help: str = "control rate, Hz",
    what: str = "Fourier reference",
    defaults: tuple[float, int] | None = None,
) -> None:
    """Add the options that choose the arm and its reference to a parser or argument group.

    Parameters
    ----------
    pp : argparse.ArgumentParser or argument group
    rate_help : str
        Help of ``--rate`` (``rbfnn nodes`` samples the reference at it rather than controls).
    what : str
        What ``--seed``, ``--period`` and ``--harmonics`` shape, for their help.
    defaults : (float, int), optional
        The period and harmonics their help names as defaults (the Fourier reference's).

    Notes
    -----
    ``--robot``, ``--rate``, ``--seed``, ``--period`` and ``--harmonics``; see
    :func:`reference_changes`.
    """
    from rbfnn.trajectories.fourier import DEFAULT_HARMONICS, DEFAULT_PERIOD

    period, harmonics = defaults or (DEFAULT_PERIOD, DEFAULT_HARMONICS)
    shown = f"{period:.4g}, 2 pi" if period == DEFAULT_PERIOD else f"{period:g}"
    pp.add_argument("--robot", default="ur5", help="registry name (rbfnn robots), chain<N>, URDF")
    pp.add_argument("--rate", type=positive_float, default=1000.0, help=rate_help)
    pp.add_argument(
        "--seed",
        type=nonnegative_int,
        default=None,
        help=f"seed of the {what} (default: the first from 0 whose reference keeps the "
        "clearances, on a Fourier reference; else 0)",
    )
    pp.add_argument(
        "--period",
        type=positive_float,
        default=None,
        help=f"{what} period, s (default {shown})",
    )
    pp.add_argument(
        "--harmonics",
        type=positive_int,
        default=None,
        help=f"{what} harmonics (default {harmonics})",
    )


def reference_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~rbfnn.experiment.ExperimentConfig` settings of
    :func:`add_reference_arguments`' options.

    ``period`` and ``harmonics`` are left out unless given, so that the configuration's own
    defaults apply.
    """
    changes: dict[str, Any] = {"robot": args.robot, "rate": args.rate, "seed": args.seed}
    if args.period is not None:
        changes["period"] = args.period
    if args.harmonics is not None:
        changes["harmonics"] = args.harmonics
    return changes


def add_arguments(pp: argparse.ArgumentParser) -> None:
    """The options of ``rbfnn run``."""
    from ..controllers import CONTROLLERS
    from ..defaults import DEFAULT_M
    from ..experiment import TRAJECTORIES

    g = pp.add_argument_group("robot, rate and reference")
    add_reference_arguments(g)
    add_arm_arguments(g)
    g.add_argument(
        "--trajectory",
        type=_reference,
        default="auto",
        metavar="{" + ",".join(TRAJECTORIES) + "} or FILE",
        help="reference: auto is the paper's on paper_2dof and a Fourier series elsewhere; "
        "quasiperiodic never repeats (incommensurate frequencies); circle and eight are tool "
        "paths (--frame, --center, --radius, --period); path is a cycle through --points; "
        "FILE.csv (header t then the joint "
        "names) or FILE.npy is a recorded joint trajectory (--cycle, --smoothing)",
    )
    g.add_argument(
        "--orientation",
        choices=("free", "hold"),
        default="free",
        help="a tool path's orientation: free, or held at the start configuration's",
    )
    g.add_argument(
        "--start",
        type=float_list,
        default=None,
        metavar="Q1,Q2,...",
        help="a tool path's start configuration, one joint coordinate per joint (default: the "
        "most manipulable of seeded ones from which the path solves)",
    )
    g.add_argument(
        "--points",
        type=_existing_csv,
        default=None,
        metavar="FILE",
        help="the waypoints of --trajectory path: a CSV with an optional t column, then the "
        "joint names (joint waypoints) or x,y,z (tool points, m)",
    )
    g.add_argument(
        "--speed",
        type=positive_float,
        default=None,
        help="the speed that times the waypoints of --trajectory path: rad/s along joint "
        "waypoints, m/s along tool points (default: their t column, else evenly over --period)",
    )
    g.add_argument(
        "--cycle",
        type=positive_float,
        default=None,
        help="the period of a recorded trajectory, s (default: detected from the samples)",
    )
    g.add_argument(
        "--smoothing",
        type=nonnegative_float,
        default=None,
        metavar="SIGMA",
        help="the noise of a recorded trajectory's samples, rad, which sets its periodic "
        "smoothing spline (0 interpolates; default: estimated from the samples)",
    )
    g.add_argument(
        "--frame",
        default=None,
        help="the frame a tool path moves (default: the arm's tool frame)",
    )
    g.add_argument(
        "--center",
        type=point,
        default=None,
        metavar="X,Y,Z",
        help="the tool path's centre in the base frame, m (default: where the frame is at a "
        "well-conditioned start configuration)",
    )
    g.add_argument(
        "--radius",
        type=positive_float,
        default=None,
        help="the circle's radius or the eight's half-width, m (default 0.1, at most 0.15 "
        "times the length of the arm's chain)",
    )
    g.add_argument("--amplitude", type=positive_float, default=1.0, help="max excursion, rad")
    g.add_argument(
        "--family",
        type=int,
        default=0,
        help="place an RBFNN's nodes on this many other members of the reference's family "
        "(seeds seed+1 ...), and run on this one (default 0: on its own reference)",
    )
    g.add_argument(
        "--family-seed",
        type=int,
        default=0,
        help="the family of a quasiperiodic reference (--seed picks the member)",
    )
    g = pp.add_argument_group("controller")
    g.add_argument(
        "--controller",
        type=_controller,
        choices=sorted(CONTROLLERS),
        default="rbfnn-o",
        metavar="NAME",
        help=f"one of {', '.join(sorted(CONTROLLERS))}",
    )
    g.add_argument(
        "--param",
        type=_param,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="controller parameter (repeatable), e.g. --param m=20 --param K1=5; a value is "
        "JSON, or numbers separated by commas for a per-joint list (--param K1=5,2 or "
        "--param K1=[5,2]), or else a string (--param centers=lattice)",
    )
    g.add_argument(
        "--m",
        type=positive_int,
        default=None,
        help="K-means node count, for rbfnn-o and rbfnn (default: the fewest, from "
        f"{DEFAULT_M}, whose predicted floor meets the target, see 'rbfnn nodes'; rbfnn-l "
        "sizes its lattice by --param lattice_levels=N)",
    )
    g.add_argument(
        "--weights",
        metavar="FILE",
        default=None,
        help="what an earlier RBFNN run learned (its DIR/weights.npz): rbfnn-o, rbfnn-l and "
        "rbfnn start learning from it (nodes, width and weights); rbfnn-frozen uses it without "
        "learning",
    )
    g = pp.add_argument_group("simulation")
    g.add_argument("--duration", type=positive_float, default=300.0, help="simulated s")
    add_plant_arguments(pp, g)
    g = pp.add_argument_group("nominal and identified model (the controllers' only)")
    g.add_argument(
        "--nominal-scale",
        type=positive_float,
        default=1.0,
        help="MBFF/CTC nominal model: link masses and inertias times this",
    )
    g.add_argument(
        "--nominal-spread",
        type=fraction,
        default=0.0,
        help="MBFF/CTC nominal model: each link's mass and inertia also times a random factor "
        "in [1 - spread, 1 + spread], spread in [0, 1)",
    )
    g.add_argument("--nominal-seed", type=int, default=0, help="seed of the per-link factors")
    g.add_argument(
        "--model",
        metavar="FILE",
        type=_existing_file,
        default=None,
        help="an identification (rbfnn identify --out FILE): its armature (each joint's whole "
        "rotor inertia, replacing --model-armature and a profile's) and links go into the arm "
        "the controllers and their default gains see; the plant keeps its own",
    )
    g.add_argument(
        "--identify",
        action="store_true",
        help="identify the arm first on the same plant and loop (60 s of excitation under PD, "
        "not counted in --duration nor kept in the result), write DIR/identified.json and "
        "give the controllers the result as --model does",
    )
    g.add_argument(
        "--supervise",
        action="store_true",
        help="run the controller under a supervisor: position, velocity and tracking-error "
        "bounds on what it measures (their rule: rbfnn.controllers.supervisor), and on a "
        "breach a safe law (PD holding where it tripped, gravity compensated), learning stopped",
    )
    g = pp.add_argument_group(
        "clearance (reported: the reference and the path taken, against the floor and the "
        "arm itself; rbfnn.trajectories.clearance)"
    )
    g.add_argument(
        "--floor",
        type=float,
        default=None,
        metavar="Z",
        help="the floor's height in the base frame, m (default: the plane the base's own "
        "geometry stands on; none on the arms the registry says have none)",
    )
    g.add_argument("--no-floor", action="store_true", help="no floor")
    g.add_argument(
        "--clearance",
        type=clearance_pair,
        default=None,
        metavar="FLOOR[,SELF]",
        help="clearances to the floor and between the arm's links, m (default 0.02,0.005)",
    )
    g.add_argument(
        "--surroundings",
        type=_existing_file,
        default=None,
        metavar="FILE",
        help="boxes and spheres of the arm's cell, base frame (TOML or JSON: "
        "rbfnn.trajectories.surroundings), kept at the floor's clearance",
    )
    g.add_argument(
        "--srdf",
        type=_existing_file,
        default=None,
        help="an SRDF whose <disable_collisions> pairs are left out of the check, replacing "
        "the generated allowed-collision matrix",
    )
    g.add_argument(
        "--allow-collision",
        action="store_true",
        help="run a reference that breaks the clearances (a --seed, tool path or file), with "
        "a warning; without it such a reference is an error. The joint limits still hold",
    )
    add_loop_arguments(pp)
    g = pp.add_argument_group("output")
    g.add_argument("--out", default=None, help="output folder (default ./rbfnn-run/ROBOT-CTRL)")
    g.add_argument(
        "--full",
        action="store_true",
        help="keep every tick of result.npz in float64 (default: compact, every tick of the "
        "first and last 20 s or two periods, at least 25 per second between them, float32)",
    )
    g.add_argument("--quiet", action="store_true", help="no progress bar")


def add_arm_arguments(g) -> None:
    """``--lock`` and ``--inertia``: how the arm is loaded (:func:`arm_changes`)."""
    g.add_argument(
        "--lock",
        type=name_list,
        default=None,
        help="joints to lock, comma-separated, in addition to the registered arm's own locks",
    )
    g.add_argument(
        "--inertia",
        choices=("repair", "strict"),
        default="repair",
        help="a link inertia slightly off physical (CAD rounding): repair it to the nearest "
        "consistent one with a warning, or refuse the URDF",
    )


def add_plant_arguments(pp: argparse.ArgumentParser, g=None) -> None:
    """The options of the simulated arm: its engine and integration (into the group ``g``, or
    a new one) and what the plant has that the URDF does not (:func:`arm_changes`)."""
    from ..engine.mujoco_plant import MUJOCO_INTEGRATORS
    from ..engine.plant import ENGINES
    from ..simulator import INTEGRATORS

    g = pp.add_argument_group("simulation") if g is None else g
    g.add_argument("--substeps", type=positive_int, default=1, help="plant steps per tick")
    g.add_argument(
        "--integrator", choices=INTEGRATORS, default="rk4", help="plant integration scheme"
    )
    g.add_argument(
        "--plant",
        choices=ENGINES,
        default=None,
        help="the engine that integrates the arm: pinocchio (default; ABA under --integrator) "
        "or mujoco (the mujoco extra: MuJoCo's mj_step on an MJCF written from the URDF, or "
        "on --mjcf)",
    )
    g.add_argument(
        "--mjcf",
        metavar="FILE",
        default=None,
        help="your MJCF of the arm, its joints named as in the URDF (implies --plant mujoco): "
        "its damping, armature, frictionloss and joint limits act",
    )
    g.add_argument(
        "--mujoco-integrator",
        type=str.lower,
        choices=tuple(MUJOCO_INTEGRATORS),
        default=None,
        help="MuJoCo's integrator (default rk4)",
    )
    g.add_argument(
        "--mujoco-timestep",
        type=positive_float,
        default=None,
        help="MuJoCo's step, s, dividing the control period (default 1 / --rate / --substeps)",
    )
    g = pp.add_argument_group("unknown dynamics (plant only)")
    g.add_argument(
        "--friction",
        type=nonnegative_float_list,
        default=[0.0],
        help="viscous friction, N m s/rad: one value, or one per joint comma-separated",
    )
    g.add_argument(
        "--coulomb",
        type=nonnegative_float_list,
        default=[0.0],
        help="Coulomb friction, N m: one value, or one per joint comma-separated",
    )
    g.add_argument("--payload", type=nonnegative_float, default=0.0, help="mass at the tool, kg")
    g.add_argument("--payload-offset", type=float_list, default=[0.0, 0.0, 0.0], help="x,y,z in m")
    g.add_argument(
        "--model-armature",
        type=nonnegative_float_list,
        default=None,
        help="rotor inertia reflected to each joint that the URDF lacks and you know (motor "
        "data sheets), kg m^2: in the plant and in the controllers' model and gains",
    )


def arm_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~rbfnn.experiment.ExperimentConfig` settings of :func:`add_arm_arguments`
    and :func:`add_plant_arguments`' options."""
    from ..errors import ParameterError

    if len(args.payload_offset) != 3:
        raise ParameterError(
            f"The '--payload-offset' option needs 3 numbers (x, y, z in m). Got "
            f"{args.payload_offset} instead."
        )
    return {
        "lock_joints": args.lock or None,  # '--lock ""': the arm's own locks
        "inertia": args.inertia,
        "substeps": args.substeps,
        "integrator": args.integrator,
        **plant_changes(args),
        "viscous": _scalar_or_list(args.friction),
        "coulomb": _scalar_or_list(args.coulomb),
        "payload": args.payload,
        "payload_offset": list(args.payload_offset),
        "model_armature": None
        if args.model_armature is None
        else _scalar_or_list(args.model_armature),
    }


def add_loop_arguments(pp: argparse.ArgumentParser) -> None:
    """The options of the loop a real arm sees: a profile, and each of its values on its own.

    Every one defaults to the profile's value (None); a list is one value, or one per joint.
    """
    from ..engine.profiles import PROFILES

    g = pp.add_argument_group(
        "the loop a real arm sees (each option replaces that one value of --profile)"
    )
    g.add_argument(
        "--profile",
        choices=tuple(PROFILES),
        default="ideal",
        help="ideal (the exact state, the command as it is), industrial or hobby; see "
        "docs/robustness.md for where each value comes from",
    )
    g.add_argument(
        "--encoder-counts",
        type=positive_float_list,
        default=None,
        help="encoder counts per turn of rotary joints, e.g. 131072 (2^17)",
    )
    g.add_argument(
        "--encoder-resolution-m",
        type=positive_float_list,
        default=None,
        help="encoder metres per count of prismatic joints",
    )
    g.add_argument(
        "--position-noise",
        type=nonnegative_float_list,
        default=None,
        help="white noise on the measured position, rad (m), standard deviation",
    )
    g.add_argument(
        "--velocity",
        default=None,
        help="the velocity the controller sees: true, sensor, diff (backward difference of the "
        "measured positions) or diff:HZ (through a first-order low-pass of cutoff HZ)",
    )
    g.add_argument(
        "--velocity-noise",
        type=nonnegative_float_list,
        default=None,
        help="white noise of a velocity sensor (--velocity sensor), rad/s",
    )
    g.add_argument(
        "--sensor-delay", type=nonnegative_int, default=None, help="measurement delay, ticks"
    )
    g.add_argument("--noise-seed", type=nonnegative_int, default=None, help="seed of the noise")
    g.add_argument(
        "--align-reference",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="compare the measurement with the reference through the same velocity estimate "
        "and delay (default), or (--no-align-reference) with the reference of the tick",
    )
    g.add_argument(
        "--command-delay", type=nonnegative_int, default=None, help="command delay, ticks"
    )
    g.add_argument(
        "--slew",
        type=positive_float_list,
        default=None,
        help="largest rate of change of the torque, N m/s",
    )
    g.add_argument(
        "--armature",
        type=nonnegative_float_list,
        default=None,
        help="rotor inertia reflected to each joint, in the plant only, kg m^2",
    )
    g.add_argument(
        "--no-load-speed",
        type=positive_float_list,
        default=None,
        help="speed at which each motor's torque falls to zero, rad/s (torque-speed envelope "
        "from the effort limit at rest)",
    )


def plant_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~rbfnn.experiment.ExperimentConfig` plant settings of the options: ``--mjcf``
    alone asks for the MuJoCo plant."""
    from ..engine.mujoco_plant import MUJOCO_INTEGRATORS

    plant = args.plant or ("mujoco" if args.mjcf is not None else "pinocchio")
    integrator = args.mujoco_integrator
    return {
        "plant": plant,
        "mjcf": args.mjcf,
        "mujoco_integrator": "RK4" if integrator is None else MUJOCO_INTEGRATORS[integrator],
        "mujoco_timestep": args.mujoco_timestep,
    }


def loop_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~rbfnn.experiment.ExperimentConfig` loop settings of the options."""
    out: dict[str, Any] = {"profile": args.profile}
    for key in LOOP_OPTIONS:
        value = getattr(args, key)
        out[key] = _scalar_or_list(value) if isinstance(value, list) else value
    return out


#: The loop options, by their ExperimentConfig names (``--encoder-counts`` is encoder_counts).
LOOP_OPTIONS = (
    "encoder_counts",
    "encoder_resolution_m",
    "position_noise",
    "velocity",
    "velocity_noise",
    "sensor_delay",
    "noise_seed",
    "align_reference",
    "command_delay",
    "slew",
    "armature",
    "no_load_speed",
)


def _takes(factory: Callable[..., Any], name: str) -> bool:
    """Whether a controller factory has a parameter ``name`` that it uses."""
    import inspect

    if name == "m" and getattr(factory, "keywords", {}).get("centers") == "lattice":
        return False  # a lattice has lattice_levels ** (3 n) nodes, whatever m says
    try:
        return name in inspect.signature(factory).parameters
    except (TypeError, ValueError):  # not inspectable: let the controller decide
        return True


def _existing_file(text: str) -> str:
    """argparse type of ``--model``: the absolute path of a file (run.json rebuilds from it)."""
    return str(Path(text).resolve())


def _existing_csv(text: str) -> str:
    """argparse type of ``--points``: the absolute path of a CSV (run.json rebuilds from it)."""
    return str(Path(text).resolve())


def _reference(text: str) -> str:
    """argparse type of ``--trajectory``: a reference kind, or a .csv or .npy file."""
    from ..experiment import TRAJECTORIES, is_recorded

    if text in TRAJECTORIES:
        return text
    if is_recorded(text):
        return str(Path(text).resolve())  # run.json rebuilds it from any directory
    raise argparse.ArgumentTypeError(
        f"expected one of {', '.join(TRAJECTORIES)}, or a .csv or .npy file of recorded "
        f"joint positions; got {text!r}"
    )


def _scalar_or_list(x: list[float]) -> float | list[float]:
    return x[0] if len(x) == 1 else list(x)


def config_from_args(args: argparse.Namespace) -> ExperimentConfig:
    """The :class:`~rbfnn.experiment.ExperimentConfig` the options describe."""
    from ..controllers import CONTROLLERS
    from ..errors import ParameterError
    from ..experiment import ExperimentConfig

    def require(option: str, param: str, what: str) -> None:
        # An option that sets a controller parameter, refused for a controller without it.
        takes = [n for n in sorted(CONTROLLERS) if _takes(CONTROLLERS[n], param)]
        if args.controller not in takes:
            raise ParameterError(
                f"The '{option}' option ({what}) is used by the controllers "
                f"{', '.join(takes)} only. Got --controller {args.controller} instead."
            )

    params = dict(args.param)
    if args.m is not None:
        require("--m", "m", "RBFNN node count")
        params["m"] = args.m
    if args.weights is not None:
        require("--weights", "start_from", "learned RBFNN weights")
        from ..controllers import Knowledge

        Knowledge.load(args.weights)  # a bad file fails here, before the run
        params["start_from"] = str(args.weights)
    if round(args.duration * args.rate) < 1:
        raise ParameterError(
            f"The '--duration' option must be at least one control period (1 / --rate = "
            f"{1 / args.rate:g} s). Got {args.duration:g} s instead."
        )
    changes: dict[str, Any] = {
        **reference_changes(args),
        **arm_changes(args),
        "controller": args.controller,
        "params": params,
        "duration": args.duration,
        "trajectory": args.trajectory,
        "frame": args.frame,
        "center": args.center,
        "radius": args.radius,
        "orientation": args.orientation,
        "start": args.start,
        "points": args.points,
        "speed": args.speed,
        "cycle": args.cycle,
        "smoothing": args.smoothing,
        "family": args.family,
        "family_seed": args.family_seed,
        "amplitude": args.amplitude,
        "nominal_scale": args.nominal_scale,
        "nominal_spread": args.nominal_spread,
        "nominal_seed": args.nominal_seed,
        "model": args.model,
        "identify": args.identify,
        "supervise": getattr(args, "supervise", False),
        **clearance_changes(args),
        **loop_changes(args),
    }
    return ExperimentConfig(**changes)


@dataclass
class RunOutcome:
    """What :func:`execute` produced, kept at hand for further outputs.

    Attributes
    ----------
    experiment : Experiment
    result : Result
    metrics : dict
        ``metrics.json``'s content.
    out : pathlib.Path
        The output folder.
    files : dict of str to pathlib.Path
        What was written.
    wall : float
        Wall-clock seconds of the simulation.
    """

    experiment: Experiment
    result: Result
    metrics: dict[str, Any]
    out: Path
    files: dict[str, Path] = field(default_factory=dict)
    wall: float = 0.0


def output_dir(args: argparse.Namespace, exp: Experiment) -> Path:
    """The output folder of ``--out`` (default ``./rbfnn-run/ROBOT-CTRL``), created and checked
    writable (:func:`rbfnn.io.prepare_output_dir`) so that a bad one fails before the run, as
    does a run whose records would not fit in memory or whose result would not fit on disk."""
    from ..engine.checks import check_memory
    from ..io import check_free_space, prepare_output_dir
    from ..result import saved_bytes

    default_out = Path("rbfnn-run") / f"{exp.robot.name}-{exp.config.controller}"
    out = prepare_output_dir(Path(args.out) if args.out else default_out, "--out")
    c, robot = exp.config, exp.robot
    ticks = int(round(c.duration / c.control_dt))
    full = getattr(args, "full", False)
    check_memory(
        "rbfnn run", ticks, c.control_dt, robot.nq, robot.nv, where="--duration on the command line"
    )
    period = exp.trajectory.period
    need = saved_bytes(ticks, c.control_dt, robot.nq, robot.nv, period=period, compact=not full)
    hint = "a shorter --duration" + (", or leave out --full" if full else "")
    check_free_space(out, need, "--out", hint)
    return out


def execute(
    args: argparse.Namespace,
    exp: Experiment,
    *,
    callback: Callable[[float, Any, Any], Any] | None = None,
    out: Path | None = None,
) -> RunOutcome:
    """Run the experiment and write ``result.npz``, ``metrics.json`` and ``run.json``.

    Parameters
    ----------
    args : argparse.Namespace
        The options (``--out``, ``--full``, ``--quiet``).
    exp : Experiment
        Built from the options (:func:`config_from_args`).
    callback : callable, optional
        ``callback(t, q, q_des)`` during the simulation (e.g. the live view).
    out : pathlib.Path, optional
        The output folder, already checked (:func:`output_dir`); default: checked here, before
        the run.

    A run that diverges is saved too (partial result, metrics of what was simulated), with
    ``status == "diverged"`` in ``run.json``.

    Raises
    ------
    rbfnn.SimulationInterrupted
        On Ctrl-C, after the ticks done so far are saved the same way (``status ==
        "interrupted"``); its message says where.
    """
    from ..errors import SimulationInterrupted
    from ..io import write_json

    config = exp.config
    out = output_dir(args, exp) if out is None else out
    label = False if args.quiet else f"{exp.robot.name} {config.controller}"
    t0 = time.perf_counter()
    interrupted = None
    try:
        result = exp.run(progress=label, callback=callback, on_divergence="return")
    except SimulationInterrupted as exc:
        interrupted, result = exc, exc.result
    wall = time.perf_counter() - t0
    # Compact unless --full: the figures, metrics and viewer need no more.
    compact = not getattr(args, "full", False)
    files = {"result": result.save(out / "result.npz", compact=compact)}
    metrics: dict[str, Any] = {}
    clearance = exp.clearance_doc(result)
    if len(result):  # no metrics of no ticks (Ctrl-C before the first)
        metrics = exp.metrics_doc(result)
        metrics["clearance"] = clearance
        files["metrics"] = write_json(out / "metrics.json", metrics)
        if hasattr(exp.controller, "knowledge"):  # an RBFNN: what it learned, to reuse
            files["weights"] = exp.controller.knowledge(result, metrics).save(out / "weights.npz")
    window, full = exp.metrics_window(result)
    files["run"] = write_json(
        out / "run.json",
        {
            "config": config.to_dict(),
            "status": result.status,
            "message": result.message,
            "window_s": window,
            "full_period": full,
            "ticks": len(result.t),
            "wall_s": wall,
            "trajectory": repr(exp.trajectory),
            # The reference generator's seed: --seed, or the checked default's.
            "seed": exp.seed,
            "controller": exp.controller.params(),
            "sensing": None if exp.sensing is None else exp.sensing.params(),
            "actuation": None if exp.actuation is None else exp.actuation.params(),
            # The rotor inertia in the arm itself, kg m^2: --model-armature or the profile's.
            "model_armature": [float(x) for x in exp.plant.robot.model.armature],
            # What --model or --identify put in the controllers' arm (their file's content).
            "identified": None
            if exp.identified is None
            else {
                "file": config.model or str(out / "identified.json"),
                **exp.identified.to_dict(),
            },
            # What the learning guard did (rbfnn.controllers.guard), for a learning controller.
            "guard": result.meta.get("guard"),
            "supervisor": result.meta.get("supervisor"),
            # How close the reference and the path taken came to the floor and the arm itself.
            "clearance": clearance,
        },
    )
    if interrupted is not None:
        raise SimulationInterrupted(
            f"{interrupted} The {len(result):,} ticks done are saved in "
            + ", ".join(str(p) for p in files.values())
            + ".",
            result,
        ) from None
    return RunOutcome(exp, result, metrics, out, files, wall)


def print_clearance(clear: dict[str, Any] | None) -> None:
    """The reference's and the path's clearance, a line each
    (:meth:`rbfnn.experiment.Experiment.clearance_doc`)."""
    clear = clear or {}
    if clear.get("error"):
        print(f"Clearance not checked: {clear['error']}")
    elif clear:
        print(_clearance_line("the reference", clear.get("reference")))
        print(_clearance_line("the path taken", clear.get("path")))


def _clearance_line(what: str, doc: dict[str, Any] | None) -> str:
    if doc is None:
        return f"Clearance of {what}: not checked."
    c_floor, c_self = doc["clearance"]
    parts = []
    if doc["floor_height"] is None:
        parts.append("no floor")
    elif doc["floor"] is None:
        parts.append("no link checked against the floor")
    else:
        h = doc["floor"]
        where = f"{h:.3g} m above" if h >= 0 else f"{-h:.3g} m below"
        parts.append(f"{where} the floor ({doc['floor_link']}, t = {doc['floor_time']:.2f} s; "
                     f"clearance {c_floor:g})")  # fmt: skip
    if doc["self_distance"] is not None:
        a, b = doc["self_pair"]
        d = doc["self_distance"]
        gap = f"{d:.3g} m between" if d >= 0 else f"{-d:.3g} m of overlap of"
        parts.append(f"{gap} {a} and {b} (t = {doc['self_time']:.2f} s; clearance "
                     f"{c_self:g})")  # fmt: skip
    else:
        parts.append("no pair of links to check")
    if doc.get("surroundings") is not None:
        link, obstacle = doc["surroundings_pair"]
        s = doc["surroundings"]
        gap = f"{s:.3g} m from" if s >= 0 else f"{-s:.3g} m into"
        parts.append(f"{gap} {obstacle} ({link}, t = {doc['surroundings_time']:.2f} s; "
                     f"clearance {c_floor:g})")  # fmt: skip
    verdict = "" if doc["ok"] else " (closer than the clearance)"
    return f"Clearance of {what}: " + "; ".join(parts) + verdict + "."


def report(outcome: RunOutcome) -> None:
    """Print the per-joint metrics of the window used and the files written."""
    exp, res, m = outcome.experiment, outcome.result, outcome.metrics
    c = exp.config
    print(
        f"{exp.robot.name} ({exp.robot.nv} joints), {c.controller}: "
        f"{len(res) * c.control_dt:g} s at {c.rate:g} Hz, {len(res.t):,} ticks in "
        f"{outcome.wall:.1f} s wall."
    )
    if exp.sensing is not None or exp.actuation is not None:
        links = [repr(x) for x in (exp.sensing, exp.actuation) if x is not None]
        print(f"Loop ({c.profile} profile): {', '.join(links)}; the metrics use the true state.")
    armature = [float(x) for x in exp.plant.robot.model.armature]
    if any(armature):  # --model-armature, or a profile's servos
        shown = f"{armature[0]:g}" if len(set(armature)) == 1 else str(armature)
        where = "plant" if exp.identified is not None else "plant and model"
        print(f"Rotor inertia in the arm ({where}): {shown} kg m^2 per joint.")
    if exp.identified is not None:
        print_model(exp)
    if c.plant == "mujoco":
        print_mujoco(c, res.meta)
    window, full = exp.metrics_window(res)
    if not m:
        print("No metrics: no tick was simulated.")
    else:
        if full:
            print(f"Metrics over the last {window:.4g} s (one period of {exp.trajectory!r}):")
        else:
            print(
                f"Metrics over all {len(res):,} ticks simulated, {window:.4g} s (less than one "
                f"period of {exp.trajectory!r}):"
            )
        units = exp.robot.units()
        mixed = len(set(units)) > 1  # prismatic beside revolute: units go on each row
        w = max(16 if mixed else 12, max(len(j) for j in exp.robot.joint_names))
        pos, eff = ("", "") if mixed else (f" ({units[0][0]})", f" ({units[0][1]})")
        print(
            f"  {'joint':<{w}}  {'MATE' + pos:>11}  {'MAAE' + eff:>11}  {'RMS' + pos:>11}"
            + ("  units" if mixed else "")
        )
        for i in range(exp.robot.nv):
            print(
                f"  {exp.robot.velocity_joint(i):<{w}}  {m['MATE'][i]:>11.3e}  "
                f"{m['MAAE'][i]:>11.3e}  {m['RMS'][i]:>11.3e}"
                + (f"  {units[i][0]}, {units[i][1]}" if mixed else "")
            )
        for u in dict.fromkeys(units):  # one max per kind of joint: rad and m do not compare
            idx = [i for i in range(exp.robot.nv) if units[i] == u]
            label = f"max ({u[0]}, {u[1]})" if mixed else "max"
            print(
                f"  {label:<{w}}  {max(m['MATE'][i] for i in idx):>11.3e}  "
                f"{max(m['MAAE'][i] for i in idx):>11.3e}  {max(m['RMS'][i] for i in idx):>11.3e}"
            )
        print_trend(m, exp.trajectory.repeats)
        print_guard(res.meta.get("guard"))
        print_supervisor(res.meta.get("supervisor"))
        if m.get("tool_error_mm") is not None:
            print(
                f"Tool ({exp.trajectory.frame}): {m['tool_error_mm']:.4g} mm at most from its "
                f"{exp.trajectory.path.shape} over the window (the reference itself: "
                f"{m['reference_path_error_mm']:.2g} mm)."
            )
    print_clearance(m.get("clearance"))
    print("Wrote " + ", ".join(str(p) for p in outcome.files.values()))


def print_guard(guard: dict[str, Any] | None) -> None:
    """What the learning guard did, one line per action (nothing when it did not act)."""
    from ..controllers.guard import GuardEvent

    events = [] if guard is None else guard.get("events", [])
    if not events:
        return
    print(f"The learning guard acted {len(events)} time(s) on the measured error:")
    for ev in events:
        print("  " + GuardEvent(**ev).describe() + ".")


def print_supervisor(summary: dict[str, Any] | None) -> None:
    """The supervisor's trips (``Result.meta["supervisor"]``), one line each."""
    if not summary:
        return
    trips = summary.get("trips", [])
    if not trips:
        print("The supervisor did not trip.")
        return
    from ..controllers.supervisor import Trip

    for tr in trips:
        print("The supervisor tripped: " + Trip(**tr).describe() + ".")


def print_model(exp: Experiment) -> None:
    """The identified values the controllers' arm carries, and where they came from."""
    ident, c = exp.identified, exp.config
    src = ident.source
    where = c.model if c.model is not None else "--identify"
    origin = ", ".join(
        [str(x) for x in (src.get("kind"), src.get("file")) if x is not None]
        + ([f"{src['profile']} profile"] if src.get("profile") else [])
        + ([f"{src['duration_s']:.3g} s"] if src.get("duration_s") else [])
    )

    def cells(values):
        return ", ".join(f"{x:.3g}" for x in values)

    print(
        f"Model of the controllers: {where} ({origin}): armature [{cells(ident.armature)}] kg "
        f"m^2 (each joint's whole rotor inertia), viscous [{cells(ident.viscous)}] N m s/rad, "
        f"Coulomb [{cells(ident.coulomb)}] N m"
        + (f", {len(ident.links)} links" if ident.links else "")
        + "; the plant keeps its own."
    )


def print_mujoco(config: ExperimentConfig, meta: dict[str, Any]) -> None:
    """The MuJoCo plant's line: its integrator and model, and the joint limits it reached."""
    model = config.mjcf if config.mjcf is not None else "an MJCF written from the URDF"
    line = f"Plant: MuJoCo, {config.mujoco_integrator}, on {model}"
    limits = meta.get("joint_limits")
    if limits:
        ticks = [
            lo + hi for lo, hi in zip(limits["ticks_lower"], limits["ticks_upper"], strict=True)
        ]
        hit = [f"{j} {n:,} ticks" for j, n in zip(limits["joints"], ticks, strict=True) if n]
        line += "; joint limits reached: " + (", ".join(hit) if hit else "none")
    print(line + ".")


TREND_WORDS = {
    "converged": "converged",
    "learning": "still learning (more time would lower it)",
    "drifting": "drifting upward",
    "short": "too few periods to judge",
}


def print_trend(metrics: dict, repeats: bool = True) -> None:
    """The worst joint at periods 1, 10 and the last, the verdict, and a warning on a drift
    that names the joints (see :func:`rbfnn.metrics.trend`)."""
    import warnings

    by, verdict = metrics.get("MATE_by_period") or [], metrics.get("trend") or {}
    if not by:
        return
    unit = "period" if repeats else f"window of {metrics['period_s']:.4g} s"
    marks = sorted({0, min(9, len(by) - 1), len(by) - 1})
    cells = ", ".join(f"{j + 1}: {max(by[j]):.2e}" for j in marks)
    state = verdict.get("state", "short")
    print(f"Worst joint's MATE by {unit}: {cells} (last); {TREND_WORDS[state]}.")
    if state == "drifting":
        joints = ", ".join(verdict["drifting_joints"])
        warnings.warn(
            f"The tracking error drifts upward on joint(s) {joints}: their last {unit}'s MATE "
            "is above 1.2 times their best; the learning rate or the width may be too high for "
            "this arm (--param gamma_rate=..., sigma=...).",
            stacklevel=2,
        )


def identify_first(
    args: argparse.Namespace, config: ExperimentConfig, exp: Experiment, out: Path
) -> Experiment:
    """``--identify``: identify the arm of ``exp`` (built without it) on its plant and loop,
    print the estimates, write ``out/identified.json``, and return the experiment whose
    controllers get them."""
    from ..experiment import build, identify

    label = False if args.quiet else f"{exp.plant.robot.name} identify"
    found = identify(config, robot=exp.plant.robot, progress=label)
    path = found.identification.save(out / "identified.json")
    print_identification(found.identification, f"Identified on the run's plant and loop ({path}):")
    rebuilt = build(config, robot=exp.plant.robot, trajectory=exp.trajectory,
                    identified=found.identification, checked=True)  # fmt: skip
    rebuilt.seed = exp.seed
    return rebuilt


def print_identification(ident: Any, title: str) -> None:
    """An identification's per-joint table, its residual and condition, under ``title``."""
    print(title)
    for line in ident.table():
        print(line)
    src = ident.source
    cutoff = f", filtered at {src['cutoff_hz']:.3g} Hz" if "cutoff_hz" in src else ""
    print(
        f"  condition number {ident.condition:.3g}; residual RMS in N m (N) per joint; "
        f"{src.get('fitted_s', 0):.3g} s of samples fitted{cutoff}."
    )


def run(args: argparse.Namespace) -> int:
    from ..experiment import build
    from ..plots import run_figures
    from . import viewer

    config = config_from_args(args)
    exp = build(config.replace(identify=False))
    out = output_dir(args, exp)  # before the run: a bad --out must not cost a simulation
    if config.identify:  # the arm as declared, identified on the same plant and loop first
        exp = identify_first(args, config, exp, out)
    with viewer.Session(args, exp.robot, trajectory=exp.trajectory) as viz:
        outcome = execute(args, exp, callback=viz.callback, out=out)
        report(outcome)
        if not outcome.result.ok:
            print(f"rbfnn: {outcome.result.message}", file=sys.stderr)
        if args.report is not None or args.html or args.view:
            name = exp.config.controller
            figures = (
                run_figures(outcome.result, outcome.out, name, units=exp.robot.units())
                if len(outcome.result)
                else []
            )
            viz.finish(
                {name: outcome.result},
                metrics={name: outcome.metrics},
                figures=figures,
                settings=exp.config.to_dict(),
                out=outcome.out,
                title=f"rbfnn run: {exp.robot.name}, {name}",
            )
    return 0 if outcome.result.ok else 1
