"""Robots for rbfnn: URDF loading, the bundled paper arm, and (by name) example-robot-data arms.

``rbfnn.robots.load("paper_2dof")``, ``load("ur5")`` or ``load("path/to/arm.urdf")`` all return
a :class:`Robot`.
"""

from __future__ import annotations

from .registry import PAPER_URDF, available, load, paper_arm
from .robot import Robot

__all__ = ["Robot", "load", "available", "paper_arm", "PAPER_URDF"]
