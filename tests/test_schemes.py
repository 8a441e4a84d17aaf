"""Node schemes at equal m: random and Latin-hypercube nodes in the box Z_d spans, and each
scheme's width rule."""

from __future__ import annotations

import numpy as np
import pytest

import rbfnn
from rbfnn.errors import ParameterError
from rbfnn.nodes import box_centers, fill_distance, kmeans_centers, sample_zd, scheme_sigma


@pytest.fixture(scope="module")
def Z(paper_traj):
    return sample_zd(paper_traj, 1e-2)[1]


def test_box_schemes_fill_the_box_seeded(Z):
    lo, hi = Z.min(0), Z.max(0)
    for scheme in ("random", "lhs"):
        C = box_centers(Z, 30, scheme, seed=3)
        assert C.shape == (30, 6) and np.all((C >= lo) & (C <= hi))
        np.testing.assert_array_equal(C, box_centers(Z, 30, scheme, seed=3))
        assert not np.array_equal(C, box_centers(Z, 30, scheme, seed=4))
    # A Latin hypercube has one node in each of the m strata of every input.
    u = (box_centers(Z, 30, "lhs") - lo) / (hi - lo)
    for col in u.T:
        np.testing.assert_array_equal(np.sort(np.floor(col * 30).astype(int)), np.arange(30))
    with pytest.raises(ParameterError, match="'random' or 'lhs'"):
        box_centers(Z, 3, "grid")


def test_width_rules(Z):
    C = kmeans_centers(Z, 20, seed=0, n_init=2)
    assert scheme_sigma(C, Z, "kmeans") == rbfnn.nodes.default_sigma(C)
    B = box_centers(Z, 20, "random")
    assert scheme_sigma(B, Z, "random") >= fill_distance(Z, B)
    assert scheme_sigma(B, Z, "random") >= rbfnn.nodes.default_sigma(B)


@pytest.mark.parametrize("scheme", ["random", "lhs"])
def test_rbfnn_runs_with_box_nodes(paper_robot, paper_traj, scheme):
    ctrl = rbfnn.RBFNN(centers=scheme, m=15)
    res = rbfnn.simulate(paper_robot, ctrl, paper_traj, duration=1.0, control_dt=1e-2)
    assert res.status == "success" and ctrl.centers_.shape == (15, 6)
    assert ctrl.sigma_ == pytest.approx(scheme_sigma(ctrl.centers_, sample_zd(paper_traj, 1e-2)[1],
                                                     scheme))  # fmt: skip


def test_lattice_spacing_equals_the_neighbour_search():
    """The closed form of a lattice's nearest distances is the tree search's, to the bit."""
    from rbfnn.nodes import (
        lattice_centers,
        lattice_levels_for,
        lattice_nearest,
        nearest_distances,
    )

    rng = np.random.default_rng(3)
    lattices = [
        lattice_centers([-1.0, 0.0, 1.0], 6),  # the paper's RBFNN-L
        lattice_centers(lattice_levels_for(rng.normal(size=(400, 6)) * [3, 1, 2, 0.5, 1, 1], 3)),
        lattice_centers([np.array([0.0, 0.1, 0.5]), np.array([2.0]), np.array([0, 1, 1.05, 3])]),
    ]
    for c in lattices:
        np.testing.assert_array_equal(lattice_nearest(c), nearest_distances(c, c, 2)[:, 1])
    # Not a full lattice: K-means-like nodes, a lattice with a node missing or repeated.
    assert lattice_nearest(rng.normal(size=(40, 6))) is None
    assert lattice_nearest(lattices[0][:-1]) is None
    assert lattice_nearest(np.vstack([lattices[0], lattices[0][:1]])) is None
