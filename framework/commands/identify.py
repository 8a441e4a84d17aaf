"""``rbfnn identify``: what an arm's URDF lacks, from an excitation run or a log.

``rbfnn identify --robot ARM [the plant and loop options of rbfnn run] --out FILE`` runs the
excitation in closed loop on the plant and loop the options describe
(:func:`rbfnn.experiment.identify`) and fits it; ``rbfnn identify --robot ARM --log FILE``
fits a log instead: a CSV of ``t``, the joint positions by joint name and ``tau_<joint>``, or
an rbfnn ``result.npz`` (:func:`rbfnn.identification.load_log`). Either way it prints each
joint's armature, viscous and Coulomb friction with their standard deviations and whether the
data excited them, the residual and the condition number, and writes FILE
(:class:`rbfnn.identification.Identification`; ``rbfnn run --model FILE`` uses it).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .args import nonnegative_float, positive_float
from .run import (
    add_arm_arguments,
    add_loop_arguments,
    add_plant_arguments,
    add_reference_arguments,
    arm_changes,
    loop_changes,
    print_identification,
)

__all__ = ["register", "add_arguments", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    pp = sub.add_parser(
        "identify",
        help="identify each joint's rotor inertia and friction (and the links) from an "
        "excitation run or a log, and write them for rbfnn run --model",
        description="Run an excitation made for identification (a Fourier series optimized "
        "for the regressor's condition, within the arm's limits) in closed loop on the plant "
        "and loop that the options describe, or read a log (--log), then fit each joint's "
        "armature, viscous and Coulomb friction, with the links held at the URDF's values "
        "(--links fits them too). Prints the estimates with their standard deviations and "
        "writes them to --out as JSON.",
    )
    add_arguments(pp)
    pp.set_defaults(func=run)


def _cutoff(text: str) -> float | str:
    """argparse type of ``--cutoff``: ``auto`` or a positive number of Hz."""
    return "auto" if text.strip().lower() == "auto" else positive_float(text)


def add_arguments(pp: argparse.ArgumentParser) -> None:
    """The options of ``rbfnn identify``."""
    from ..identification import EXCITATION_DURATION, EXCITATION_HARMONICS, EXCITATION_PERIOD

    g = pp.add_argument_group("robot, rate and excitation")
    add_reference_arguments(
        g, what="excitation", defaults=(EXCITATION_PERIOD, EXCITATION_HARMONICS)
    )
    add_arm_arguments(g)
    g.add_argument(
        "--amplitude",
        type=positive_float,
        default=1.0,
        help="the excitation's largest excursion, rad (m)",
    )
    g.add_argument(
        "--margin",
        type=_fraction_below_half,
        default=0.1,
        help="fraction of each joint's limits the excitation keeps free",
    )
    g = pp.add_argument_group("identification")
    g.add_argument(
        "--duration",
        type=positive_float,
        default=EXCITATION_DURATION,
        help="seconds of excitation (the first period a probe at half amplitude)",
    )
    g.add_argument(
        "--log",
        metavar="FILE",
        default=None,
        help="fit this log instead of running the excitation: a CSV (t, the joints by name, "
        "tau_<joint>) or an rbfnn result.npz (what its controller measured and commanded)",
    )
    g.add_argument(
        "--torque-delay",
        type=nonnegative_float,
        default=None,
        metavar="S",
        help="a CSV log's torques act this many seconds after their time stamp (default 0, "
        "measured torques; a command sent under a hold with d ticks of delay: (d + 0.5) ticks)",
    )
    g.add_argument(
        "--cutoff",
        type=_cutoff,
        default="auto",
        metavar="HZ",
        help="the zero-phase low-pass of positions and torques, Hz, or auto (the highest, up "
        "to 20 Hz, at which the accelerations' noise is at most 3 percent of their RMS)",
    )
    g.add_argument(
        "--holdout",
        type=_fraction_below_half,
        default=0.0,
        metavar="F",
        help="with --log: fit on the first 1 - F of the log in time, and print how well the "
        "fit and the URDF alone predict the torques of the last F (RMS); F in [0, 0.5)",
    )
    g.add_argument(
        "--links",
        action="store_true",
        help="fit the links' inertial parameters too (their identifiable base set, pulled "
        "toward the URDF's values, physically consistent)",
    )
    add_plant_arguments(pp)
    add_loop_arguments(pp)
    g = pp.add_argument_group("output")
    g.add_argument(
        "--out",
        metavar="FILE",
        default=None,
        help="the JSON file written (default ./rbfnn-identify/ROBOT.json)",
    )
    g.add_argument("--quiet", action="store_true", help="no progress bar")


def print_holdout(robot, ident, held, share: float) -> None:
    """How the fit and the URDF alone predict the held-out torques: RMS per joint and in all."""
    import numpy as np
    import pinocchio as pin

    data = robot.model.createData()
    urdf = np.array([pin.rnea(robot.model, data, *x) for x in zip(held.q, held.v, held.a,
                                                                    strict=True)])  # fmt: skip
    rows = {"the URDF alone": held.tau - urdf,
            "identified": held.tau - ident.torque(robot, held.q, held.v, held.a)}  # fmt: skip
    print(f"Held out, the last {share:.0%} of the log ({held.duration:.1f} s), torque RMS (N m):")
    for label, r in rows.items():
        per = ", ".join(f"{x:.3g}" for x in np.sqrt(np.mean(r**2, axis=0)))
        print(f"  {label:<15} {float(np.sqrt(np.mean(r**2))):.4g} in all ({per})")
    ratio = np.sqrt(np.mean(rows["the URDF alone"] ** 2) / np.mean(rows["identified"] ** 2))
    print(f"  the identification predicts them {ratio:.3g} times better than the URDF alone.")


def _fraction_below_half(text: str) -> float:
    x = nonnegative_float(text)
    if not x < 0.5:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 0.5), got {text!r}")
    return x


def run(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..experiment import ExperimentConfig, build_robot, identify
    from ..identification import fit, load_log
    from ..io import prepare_output_file

    config = ExperimentConfig(
        robot=args.robot,
        rate=args.rate,
        seed=args.seed,
        controller="pd",
        amplitude=args.amplitude,
        margin=args.margin,
        **arm_changes(args),
        **loop_changes(args),
    )
    if args.log is None and args.torque_delay is not None:
        raise ParameterError(
            "The '--torque-delay' option is a CSV log's (--log); the excitation knows its own "
            "command delay."
        )
    if args.log is None and args.holdout:
        raise ParameterError(
            "The '--holdout' option holds out the end of a log (--log); an excitation is "
            "judged by its standard deviations."
        )
    robot = build_robot(config)
    default = Path("rbfnn-identify") / f"{robot.name}.json"
    out = prepare_output_file(args.out or default, "--out")
    if args.log is not None:
        data = load_log(args.log, robot, cutoff=args.cutoff, torque_delay=args.torque_delay)
        held = None
        if args.holdout:
            data, held = data.split(1.0 - args.holdout)
        ident = fit(robot, data, links=args.links)
        title = f"{robot.name} ({robot.nv} joints), identified from {args.log}:"
        if held is not None:
            title = (
                f"{robot.name} ({robot.nv} joints), identified from the first "
                f"{1 - args.holdout:.0%} of {args.log} ({data.duration:.1f} s):"
            )
    else:
        if round(args.duration * args.rate) < 2:
            raise ParameterError(
                f"The '--duration' option must be at least two control periods. Got "
                f"{args.duration:g} s instead."
            )
        label = False if args.quiet else f"{robot.name} identify"
        found = identify(config, robot=robot, duration=args.duration, links=args.links,
                         cutoff=args.cutoff, period=args.period, harmonics=args.harmonics,
                         progress=label)  # fmt: skip
        ident = found.identification
        loop = f"{config.profile} profile" if config.profile != "ideal" else "the ideal loop"
        title = (
            f"{robot.name} ({robot.nv} joints), identified from {args.duration:g} s of "
            f"excitation on {loop} ({found.trajectory!r}):"
        )
    print_identification(ident, title)
    if ident.links:
        base = ident.source.get("link_base", {})
        print(
            f"  links: {len(ident.links)} bodies fitted, {base.get('excited', '?')} of "
            f"{base.get('identifiable', '?')} identifiable combinations excited."
        )
    if not math.isfinite(ident.condition):
        print("  (a parameter's column is empty: see the warning above)")
    if args.log is not None and held is not None:
        print_holdout(robot, ident, held, args.holdout)
    print(f"Wrote {ident.save(out)}")
    return 0
