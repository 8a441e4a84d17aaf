"""Fourier and spline references on any arm: derivatives, periodicity, limits; PE measures."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rbfnn
from rbfnn.errors import ParameterError, TrajectoryError
from rbfnn.nodes import (
    comparable_lattice,
    fill_distance,
    kmeans_centers,
    node_report,
    pe_level,
    sample_zd,
    separation_distance,
)
from rbfnn.trajectories import (
    DEFAULT_ACCELERATION_LIMIT,
    FourierTrajectory,
    PeriodicSpline,
    check_limits,
    limit_usage,
    paper_trajectory,
)


@pytest.fixture(scope="module")
def arms():
    return {name: rbfnn.robots.load(name) for name in ("ur5", "panda", "kinova", "chain12")}


def _fd_check(traj, t):
    """Central differences of q and qd against the analytic qd and qdd."""
    h = 1e-5
    q1, v1, _ = traj.evaluate(t - h)
    q2, v2, _ = traj.evaluate(t + h)
    _, v, a = traj.evaluate(t)
    np.testing.assert_allclose((q2 - q1) / (2 * h), v, atol=1e-6 * max(1, np.abs(v).max()))
    np.testing.assert_allclose((v2 - v1) / (2 * h), a, atol=1e-5 * max(1, np.abs(a).max()))


def test_fourier_series_values_and_derivatives():
    a = np.array([[0.5, 0.0], [0.0, 0.1]])
    b = np.array([[0.0, 0.2], [0.3, 0.0]])
    tr = FourierTrajectory([0.1, -0.2], a, b, period=2.0)
    t = np.linspace(0, 5, 37)
    w = np.pi
    q, _, _ = tr.evaluate(t)
    expected = np.c_[
        0.1 + 0.5 * np.sin(w * t) + 0.3 * np.cos(2 * w * t),
        -0.2 + 0.2 * np.cos(w * t) + 0.1 * np.sin(2 * w * t),
    ]
    np.testing.assert_allclose(q, expected, atol=1e-12)
    _fd_check(tr, t)
    # Long runs keep full precision: the phase is reduced modulo the period.
    np.testing.assert_allclose(tr.evaluate([1e6 + 0.3])[0], tr.evaluate([0.3])[0], atol=1e-9)
    with pytest.raises(TrajectoryError, match="Fourier coefficients"):
        FourierTrajectory([0.0, 0.0], np.zeros((2, 2)), np.zeros((3, 2)), 1.0)


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova", "chain12"])
def test_random_fourier_references_stay_inside_the_limits(arms, name):
    r = arms[name]
    margin = 0.1
    tr = FourierTrajectory.random(r, period=5.0, harmonics=3, seed=4, margin=margin)
    tr.check_periodic()
    # An independent check on a grid finer than the one the scaling used.
    t = np.linspace(0, tr.period, 20011)
    q, v, a = tr.evaluate(t)
    lo, hi = r.angle_limits()
    fin = np.isfinite(lo)
    span = hi[fin] - lo[fin]
    assert np.all(q[:, fin] >= lo[fin] + margin * span - 1e-9)
    assert np.all(q[:, fin] <= hi[fin] - margin * span + 1e-9)
    assert np.all(np.abs(v) <= (1 - margin) * r.velocity_limit + 1e-9)
    assert np.all(np.abs(a) <= (1 - margin) * DEFAULT_ACCELERATION_LIMIT + 1e-9)
    # It moves: every joint uses a good part of one of its limits.
    use = limit_usage(tr, r)
    assert np.all(np.maximum.reduce([use["position"], use["velocity"], use["acceleration"]]) > 0.3)
    # Seeded: the same call gives the same reference.
    again = FourierTrajectory.random(r, period=5.0, harmonics=3, seed=4, margin=margin)
    np.testing.assert_array_equal(again.evaluate([1.0])[0], tr.evaluate([1.0])[0])


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    harmonics=st.integers(1, 5),
    period=st.floats(1.0, 20.0),
    margin=st.floats(0.0, 0.3),
)
def test_random_references_respect_limits_for_any_seed(arms, seed, harmonics, period, margin):
    r = arms["ur5"]
    tr = FourierTrajectory.random(
        r, period=period, harmonics=harmonics, seed=seed, margin=margin, center="middle"
    )
    use = limit_usage(tr, r, samples=8192)
    assert use["velocity"].max() <= 1 - margin + 1e-6
    assert use["acceleration"].max() <= 1 - margin + 1e-6
    assert use["position"].max() <= 1 - 2 * margin + 1e-6


def test_limit_violations_name_the_joint(arms):
    r = arms["panda"]
    fast = FourierTrajectory(np.zeros(7), np.full((1, 7), 0.5), np.zeros((1, 7)), period=0.5)
    with pytest.raises(TrajectoryError, match="limit of joint 'panda_joint1'"):
        check_limits(fast, r)
    far = FourierTrajectory(np.full(7, 2.8), np.full((1, 7), 0.01), np.zeros((1, 7)), period=20.0)
    with pytest.raises(TrajectoryError, match="position range of joint 'panda_joint2'"):
        check_limits(far, r)
    with pytest.raises(ParameterError, match="'center' parameter"):
        FourierTrajectory.random(r, center=np.full(7, 10.0))
    with pytest.raises(ParameterError, match="'harmonics' parameter"):
        FourierTrajectory.random(r, harmonics=0)


def test_periodic_spline_through_waypoints():
    W = np.array([[0.0, 1.0], [0.5, 0.2], [1.0, -0.3], [0.2, 0.1], [-0.4, 0.6]])
    tr = PeriodicSpline(W, period=4.0)
    q, _, _ = tr.evaluate(np.arange(5) * 0.8)
    np.testing.assert_allclose(q, W, atol=1e-12)
    tr.check_periodic()
    # Smooth across the period boundary: q, q', q'' agree just before and just after T.
    before = np.hstack(tr.evaluate([4.0 - 1e-7]))
    after = np.hstack(tr.evaluate([4.0 + 1e-7]))
    np.testing.assert_allclose(before, after, atol=1e-4)
    _fd_check(tr, np.linspace(0.1, 7.9, 23))
    # Uneven times, and a closing waypoint equal to the first are accepted.
    tr2 = PeriodicSpline(np.vstack([W, W[:1]]), 4.0, times=[0, 0.5, 1.5, 2.0, 3.5, 4.0][:5])
    np.testing.assert_allclose(tr2.evaluate([1.5])[0][0], W[2], atol=1e-12)
    with pytest.raises(TrajectoryError, match="'times' parameter of PeriodicSpline"):
        PeriodicSpline(W, 4.0, times=[0, 1, 1, 2, 3])
    with pytest.raises(TrajectoryError, match="at least 2 distinct"):
        PeriodicSpline([[1.0, 2.0]], 1.0)


def test_pe_level_of_one_node_has_a_closed_form():
    """Z_d of the paper lies on a sphere of radius sqrt(3): S = exp(-3 / s^2) at the origin."""
    tr = paper_trajectory()
    sigma = 1.3
    level = pe_level(tr, np.zeros((1, 6)), sigma, samples=512)
    assert level == pytest.approx(2 * np.pi * np.exp(-6 / sigma**2), rel=1e-12)


def test_fill_and_separation_distances():
    c = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 3.0]])
    assert separation_distance(c) == pytest.approx(0.5)
    assert separation_distance(c[:1]) == np.inf
    Z = np.array([[0.5, 0.0], [0.0, 1.5], [2.0, 0.0]])
    assert fill_distance(Z, c) == pytest.approx(1.5)


def test_comparable_lattice_is_the_smallest_even_one():
    rng = np.random.default_rng(0)
    Z = rng.uniform(-1, 1, (500, 4)) * [4.0, 1.0, 1.0, 0.0]  # last input constant
    for m in (1, 5, 20, 40):
        C, levels = comparable_lattice(Z, m)
        assert len(C) == int(np.prod(levels)) >= m and levels[3] == 1
        assert levels[0] >= levels[1]  # the widest input gets its levels first
    C, levels = comparable_lattice(Z, 20)
    assert levels == [5, 2, 2, 1]


def test_kmeans_nodes_are_more_exciting_than_a_lattice_on_the_paper_arm():
    tr = paper_trajectory()
    _, Z = sample_zd(tr, 0.01)
    for m in (10, 20):
        km = node_report(tr, kmeans_centers(Z, m, n_init=2), kind="kmeans", samples=1024)
        L, levels = comparable_lattice(Z, m)
        lat = node_report(tr, L, kind="lattice", samples=1024, levels=levels)
        assert lat.m >= km.m
        assert km.pe_level > 100 * max(lat.pe_level, 1e-12)
        assert km.fill_distance < lat.fill_distance
        assert km.pe_upper >= km.pe_level > 0
