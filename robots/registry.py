"""Robots by name: the bundled paper arm, the fixed-base arms of example-robot-data, generated
chains, and paths to URDF files.

example-robot-data's wheel ships its URDFs and meshes (under ``cmeel.prefix/share/
example-robot-data/robots``) but no Python loader; :func:`robot_data_dir` finds that folder
through the installed distribution's file list (``importlib.metadata``), so nothing depends on
where Python is installed. Each :class:`RobotEntry` names a file inside it, the joints to lock
(grippers, the other arm, a mobile base's wheels) and the tool frame where a payload sits.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rbfnn.errors import URDFError

from .robot import Robot

__all__ = [
    "PAPER_URDF",
    "RobotEntry",
    "ROBOTS",
    "paper_arm",
    "load",
    "available",
    "robot_data_dir",
    "entry",
]

#: The paper's 2-DOF arm, shipped with the package.
PAPER_URDF = Path(__file__).with_name("urdf") / "paper_2dof.urdf"

# Where the wheel puts the data (cmeel layout), relative to the distribution's root.
_CMEEL_ROBOTS = "cmeel.prefix/share/example-robot-data/robots"
_SHARE_ROBOTS = "share/example-robot-data/robots"


#: Why the double pendulums have no floor: they hang from their base.
_HANGING = "a hanging demonstrator: it swings below its base"
#: ... and the paper's arm.
PAPER_NO_FLOOR = "the paper's arm: its reference is the paper's, in the plane of its motion"


@dataclass(frozen=True)
class RobotEntry:
    """A fixed-base arm of example-robot-data, as rbfnn loads it.

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"ur5"``.
    file : str
        The URDF, relative to example-robot-data's ``robots`` folder.
    description : str
        One line for ``rbfnn robots``.
    keep : tuple of str, optional
        The arm's joints; every other movable joint of the file is locked (a second arm, a
        head, a torso, wheels, fingers). ``None``: see ``lock``.
    lock : tuple of str
        Joints to lock when ``keep`` is None (e.g. gripper fingers).
    tool : str, optional
        The frame a payload is attached to (:func:`rbfnn.robots.with_payload`); default the
        frame farthest out on the last joint.
    no_floor : str, optional
        Why the arm has no floor by default (:attr:`rbfnn.Robot.no_floor`); None: it has one.
    """

    name: str
    file: str
    description: str
    keep: tuple[str, ...] | None = None
    lock: tuple[str, ...] = ()
    tool: str | None = None
    no_floor: str | None = None

    def path(self) -> Path:
        """The URDF file in the installed example-robot-data."""
        return robot_data_dir() / self.file


def _arm(prefix: str, names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(prefix + n for n in names)


_UR = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
_UR_JOINTS = tuple(j + "_joint" for j in _UR)
_BAXTER = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
_PR2 = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upper_arm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
_SEVEN = tuple(f"{i}_joint" for i in range(1, 8))

#: Every fixed-base arm of example-robot-data that rbfnn registers, by name.
ROBOTS: dict[str, RobotEntry] = {
    e.name: e
    for e in (
        RobotEntry(
            "ur3", "ur_description/urdf/ur3_robot.urdf", "Universal Robots UR3", tool="tool0"
        ),
        RobotEntry(
            "ur3_limited",
            "ur_description/urdf/ur3_joint_limited_robot.urdf",
            "UR3, joint limits +-pi",
            tool="tool0",
        ),
        RobotEntry(
            "ur3_gripper",
            "ur_description/urdf/ur3_gripper.urdf",
            "UR3 with a gripper",
            tool="tool0",
        ),
        RobotEntry(
            "ur5", "ur_description/urdf/ur5_robot.urdf", "Universal Robots UR5", tool="tool0"
        ),
        RobotEntry(
            "ur5_limited",
            "ur_description/urdf/ur5_joint_limited_robot.urdf",
            "UR5, joint limits +-pi",
            tool="tool0",
        ),
        RobotEntry(
            "ur5_gripper",
            "ur_description/urdf/ur5_gripper.urdf",
            "UR5 with a gripper",
            tool="tool0",
        ),
        RobotEntry(
            "ur10", "ur_description/urdf/ur10_robot.urdf", "Universal Robots UR10", tool="tool0"
        ),
        RobotEntry(
            "ur10_limited",
            "ur_description/urdf/ur10_joint_limited_robot.urdf",
            "UR10, joint limits +-pi",
            tool="tool0",
        ),
        RobotEntry(
            "panda",
            "panda_description/urdf/panda.urdf",
            "Franka Emika Panda, fingers locked",
            lock=("panda_finger_joint1", "panda_finger_joint2"),
            tool="panda_hand_tcp",
        ),
        RobotEntry(
            "kinova",
            "kinova_description/robots/kinova.urdf",
            "Kinova Jaco2 j2s6s200, three continuous joints (nq = 9, nv = 6)",
            tool="j2s6s200_end_effector",
        ),
        RobotEntry("xarm7", "xarm_description/urdf/xarm7.urdf", "UFactory xArm7", tool="link_eef"),
        RobotEntry(
            "z1",
            "z1_description/urdf/z1.urdf",
            "Unitree Z1, gripper locked",
            lock=("jointGripper",),
        ),
        # Its gripper joint shares its name with a link, which pin.buildReducedModel cannot
        # lock: the jaw stays a (light) sixth joint.
        RobotEntry("so100", "so_arm_description/urdf/so100.urdf", "SO-ARM100, jaw joint included"),
        RobotEntry(
            "so101",
            "so_arm_description/urdf/so101.urdf",
            "SO-ARM101, gripper locked",
            lock=("gripper",),
        ),
        RobotEntry(
            "baxter_left",
            "baxter_description/urdf/baxter.urdf",
            "Rethink Baxter, left arm (head, right arm and fingers locked)",
            keep=_arm("left_", _BAXTER),
            tool="left_gripper",
        ),
        RobotEntry(
            "baxter_right",
            "baxter_description/urdf/baxter.urdf",
            "Rethink Baxter, right arm (head, left arm and fingers locked)",
            keep=_arm("right_", _BAXTER),
            tool="right_gripper",
        ),
        RobotEntry(
            "tiago_arm",
            "tiago_description/robots/tiago.urdf",
            "PAL TIAGo, arm (torso, head, hand and wheels locked)",
            keep=_arm("arm_", _SEVEN),
            tool="hand_grasping_frame",
        ),
        RobotEntry(
            "tiago_pro_arm",
            "tiago_pro_description/robots/tiago_pro.urdf",
            "PAL TIAGo Pro, left arm (everything else locked)",
            keep=_arm("arm_left_", _SEVEN),
            tool="arm_left_tool_link",
        ),
        RobotEntry(
            "talos_arm",
            "talos_data/robots/talos_left_arm.urdf",
            "PAL Talos, left arm, gripper locked",
            lock=("gripper_left_joint",),
            tool="wrist_left_ft_tool_link",
            no_floor="a humanoid's arm alone: it hangs from its shoulder, far above the floor",
        ),
        RobotEntry(
            "pr2_left_arm",
            "pr2_description/urdf/pr2.urdf",
            "Willow Garage PR2, left arm, two continuous joints (nq = 9, nv = 7)",
            keep=_arm("l_", _PR2),
            tool="l_gripper_tool_frame",
        ),
        RobotEntry(
            "double_pendulum",
            "double_pendulum_description/urdf/double_pendulum.urdf",
            "double pendulum",
            no_floor=_HANGING,
        ),
        RobotEntry(
            "double_pendulum_continuous",
            "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
            "double pendulum, continuous joints (nq = 4, nv = 2)",
            no_floor=_HANGING,
        ),
        RobotEntry(
            "double_pendulum_simple",
            "double_pendulum_description/urdf/double_pendulum_simple.urdf",
            "double pendulum, simple geometry",
            no_floor=_HANGING,
        ),
        RobotEntry("asr_twodof", "asr_twodof_description/urdf/TwoDofs.urdf", "ASR two-link arm"),
        RobotEntry(
            "finger_edu",
            "finger_edu_description/robots/finger_edu.urdf",
            "Open Dynamic Robot Initiative FingerEdu, 3-DOF finger",
            no_floor="mounted above its workspace: the finger reaches down below its base",
        ),
    )
}

# "chain5:3", and "chain5-s3", the name that arm gets (and results store).
_CHAIN = re.compile(r"chain(\d+)(?:(?::|-s)(\d+))?")


def robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data.

    Looked up, in order, through the installed distribution's file list (the wheel's
    ``cmeel.prefix/share/example-robot-data/robots``), the ``example_robot_data`` Python
    package when one is installed (conda, robotpkg), and ``<sys.prefix>/share``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    rbfnn.errors.URDFError
        example-robot-data is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        fast = Path(str(dist.locate_file(_CMEEL_ROBOTS)))
        if fast.is_dir():
            return fast
        for f in dist.files or ():
            posix = f.as_posix()
            i = posix.find(_SHARE_ROBOTS + "/")
            if i >= 0:
                root = Path(str(dist.locate_file(posix[: i + len(_SHARE_ROBOTS)])))
                if root.is_dir():
                    return root
    if importlib.util.find_spec("example_robot_data") is not None:
        try:
            import example_robot_data  # type: ignore[import-not-found]

            return Path(example_robot_data.getModelPath("ur_description"))
        except (ImportError, OSError, AttributeError):
            pass
    cand = Path(sys.prefix) / _SHARE_ROBOTS
    if cand.is_dir():
        return cand
    raise URDFError(
        "example-robot-data",
        "is not installed (no share/example-robot-data/robots folder found); install it with "
        "'pip install example-robot-data'.",
    )


def paper_arm() -> Robot:
    """The 2-DOF arm of the paper's Section VI (see ``robots/urdf/paper_2dof.urdf``)."""
    return Robot.from_urdf(PAPER_URDF, name="paper_2dof")


def available() -> dict[str, str]:
    """Robot names :func:`load` accepts, with a one-line description each."""
    out = {"paper_2dof": f"the paper's 2-DOF arm ({PAPER_URDF.name}, bundled)"}
    out.update({name: e.description for name, e in ROBOTS.items()})
    out["chain<N>[:<seed>]"] = "a generated N-joint serial arm, see rbfnn.robots.chain"
    return out


def entry(name: str) -> RobotEntry:
    """The registry entry of an example-robot-data arm (:class:`RobotEntry`)."""
    try:
        return ROBOTS[name.lower()]
    except KeyError:
        raise URDFError(
            name, f"is not a registered robot; known names: {sorted(ROBOTS)}."
        ) from None


def _load_entry(e: RobotEntry, **kwargs) -> Robot:
    path = e.path()
    extra = kwargs.pop("lock_joints", None)
    lock = _entry_locks(e, path) if (e.keep is not None or e.lock) else {}
    # A user's locks add to the entry's: locking panda_joint7 must not unlock the fingers. A
    # value given (dict) wins; a bare name keeps the entry's value, or 0 for a new joint.
    if isinstance(extra, dict):
        lock.update(extra)
    else:
        for n in extra or ():
            lock.setdefault(n, 0.0)
    lock = lock or None
    kwargs.setdefault("name", e.name)
    robot = Robot.from_urdf(path, lock_joints=lock, **kwargs)
    robot.tool_frame = e.tool
    robot.no_floor = e.no_floor
    return robot


def _entry_locks(e: RobotEntry, path: Path) -> dict[str, float]:
    """Joints to lock for an entry, each at 0 moved into its limits (rad or m)."""
    import pinocchio as pin

    from .robot import _package_search_path
    from .urdf_check import read_urdf

    with warnings.catch_warnings():  # Robot.from_urdf reads the file again and warns then
        warnings.simplefilter("ignore")
        xml = read_urdf(path, _package_search_path(path, None)).xml
    model = pin.buildModelFromXML(xml)
    names = [model.names[j] for j in range(1, model.njoints)]
    if e.keep is not None:
        missing = [k for k in e.keep if k not in names]
        if missing:
            raise URDFError(path, f"has no joint(s) {missing} for registry entry {e.name!r}.")
        lock = [n for n in names if n not in e.keep]
    else:
        lock = list(e.lock)
    out = {}
    for name in lock:
        j = model.joints[model.getJointId(name)]
        if j.nq == 1:
            lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
            out[name] = float(np.clip(0.0, lo, hi))
        else:
            out[name] = 0.0
    return out


def load(name_or_path: str | os.PathLike, **kwargs) -> Robot:
    """Load a robot by registry name or from a URDF path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name from :func:`available` (``"paper_2dof"``, ``"ur5"``, ``"panda"``, ...),
        ``"chain<N>"`` or ``"chain<N>:<seed>"`` for a generated arm (:func:`rbfnn.robots.chain`;
        ``"chain<N>-s<seed>"``, the name such an arm gets and results store, is accepted too),
        or a path to a ``.urdf`` file.
    **kwargs
        Passed to :meth:`Robot.from_urdf` (``lock_joints``, ``package_dirs``, ``name``,
        ``inertia``). For a registered arm, ``lock_joints`` adds to the entry's own locks (the
        Panda's fingers stay locked when ``lock_joints=["panda_joint7"]``); a value given in a
        dict for one of the entry's joints replaces the entry's. To load the file without the
        entry's locks, use ``Robot.from_urdf(entry(name).path())``.

    Raises
    ------
    rbfnn.errors.URDFError
        Unknown name, or a file that cannot be loaded.
    """
    key = str(name_or_path)
    if key == "paper_2dof":
        # The file's stem names it "paper_2dof", as paper_arm() does, unless kwargs say otherwise.
        robot = Robot.from_urdf(PAPER_URDF, **kwargs)
        robot.no_floor = PAPER_NO_FLOOR
        return robot
    if key.lower() in ROBOTS:
        return _load_entry(ROBOTS[key.lower()], **kwargs)
    match = _CHAIN.fullmatch(key.lower())
    if match:
        from .chain import chain

        seed = int(match.group(2) or 0)
        return chain(int(match.group(1)), seed=seed, **kwargs)
    p = Path(key).expanduser()
    if p.suffix.lower() in (".urdf", ".xml") or p.exists() or os.sep in key:
        return Robot.from_urdf(p, **kwargs)
    raise URDFError(
        key,
        f"is neither a known robot name nor a URDF path; known names: {sorted(available())}.",
    )
