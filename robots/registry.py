"""Robots by name: the bundled paper arm, and paths to URDF files."""

from __future__ import annotations

import os
from pathlib import Path

from rbfnn.errors import URDFError

from .robot import Robot

__all__ = ["PAPER_URDF", "paper_arm", "load", "available"]

#: The paper's 2-DOF arm, shipped with the package.
PAPER_URDF = Path(__file__).with_name("urdf") / "paper_2dof.urdf"


def paper_arm() -> Robot:
    """The 2-DOF arm of the paper's Section VI (see ``robots/urdf/paper_2dof.urdf``)."""
    return Robot.from_urdf(PAPER_URDF, name="paper_2dof")


def available() -> dict[str, str]:
    """Robot names :func:`load` accepts, with a one-line description each."""
    return {"paper_2dof": f"the paper's 2-DOF arm ({PAPER_URDF.name}, bundled)"}


def load(name_or_path: str | os.PathLike, **kwargs) -> Robot:
    """Load a robot by registry name or from a URDF path.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name from :func:`available`, or a path to a ``.urdf`` file.
    **kwargs
        Passed to :meth:`Robot.from_urdf` (``lock_joints``, ``package_dirs``, ``name``).

    Raises
    ------
    rbfnn.errors.URDFError
        Unknown name, or a file that cannot be loaded.
    """
    key = str(name_or_path)
    if key == "paper_2dof":
        return paper_arm() if not kwargs else Robot.from_urdf(PAPER_URDF, **kwargs)
    p = Path(key).expanduser()
    if p.suffix.lower() in (".urdf", ".xml") or p.exists() or os.sep in key:
        return Robot.from_urdf(p, **kwargs)
    raise URDFError(
        key,
        f"is neither a known robot name nor a URDF path; known names: {sorted(available())}.",
    )
