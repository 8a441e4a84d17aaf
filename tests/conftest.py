"""Shared fixtures: the paper arm and reference, and the optional ../shared/paper data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rbfnn
from rbfnn.trajectories import paper_trajectory

REPO = Path(__file__).resolve().parents[1]
SHARED_PAPER = REPO.parent / "shared" / "paper"


@pytest.fixture(scope="session")
def paper_robot() -> rbfnn.Robot:
    return rbfnn.robots.load("paper_2dof")


@pytest.fixture(scope="session")
def paper_traj():
    return paper_trajectory()


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def shared_paper_file(name: str) -> Path:
    """A file of ../shared/paper, or skip the test when that folder is not there."""
    p = SHARED_PAPER / name
    if not p.is_file():
        pytest.skip(f"{p} not present (the paper's data stay outside the project)")
    return p
