"""Shared fixtures: the paper arm and reference, and the optional ../shared/paper data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rbfnn
from rbfnn.trajectories import paper_trajectory

REPO = Path(__file__).resolve().parents[1]
SHARED_PAPER = REPO.parent / "shared" / "paper"


@pytest.fixture(scope="session", autouse=True)
def _collision_cache(tmp_path_factory):
    """The clearance check's cache (rbfnn.robots.collision_cache) in the session's own folder,
    not the user's: every session builds what it checks."""
    import os

    old = os.environ.get("RBFNN_CACHE_DIR")
    os.environ["RBFNN_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("RBFNN_CACHE_DIR", None)
    else:
        os.environ["RBFNN_CACHE_DIR"] = old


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


def assert_same_run(a: rbfnn.Result, b: rbfnn.Result, atol: float = 1e-12) -> None:
    """Two runs of the same experiment (e.g. a batch's and the sequential one) agree: their
    states, errors, torques and learned-state snapshots, to ``atol``."""
    for k in ("q", "v", "e", "tau_fb", "tau_ff"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=0, atol=atol, err_msg=k)
    assert a.extras.keys() == b.extras.keys()
    for k, arr in b.extras.items():
        np.testing.assert_allclose(a.extras[k], arr, rtol=0, atol=atol, err_msg=k)
