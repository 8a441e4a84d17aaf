"""``rbfnn paper --published``: the replay of the authors' procedure against Table I."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import shared_paper_file

from rbfnn.cli import main
from rbfnn.errors import ParameterError
from rbfnn.paper import PUBLISHED
from rbfnn.published import (
    arm_parameters,
    load_centers,
    match_report,
    matches_printed,
    printed_unit,
    replay,
    slipped_dynamics,
    true_dynamics,
)


def test_closed_form_parameters_come_from_the_urdf(paper_robot, rng):
    """true_dynamics (read off the Pinocchio model) is Pinocchio's M, C, G."""
    P = arm_parameters(paper_robot)
    for _ in range(20):
        q, v = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        m11, m12, m22, c11, c12, c21, g1, g2 = true_dynamics(P, *q, *v)
        np.testing.assert_allclose(paper_robot.mass_matrix(q), [[m11, m12], [m12, m22]], atol=1e-12)
        np.testing.assert_allclose(
            paper_robot.coriolis_matrix(q, v), [[c11, c12], [c21, 0]], atol=1e-12
        )
        np.testing.assert_allclose(paper_robot.gravity(q), [g1, g2], atol=1e-12)


def test_the_plant_slip_swaps_v1_and_q2(paper_robot):
    P = arm_parameters(paper_robot)
    q1, q2, v1, v2 = 0.3, -0.7, 1.1, 0.4
    slip = slipped_dynamics(P, q1, q2, v1, v2)
    swapped = true_dynamics(P, q1, v1, q2, v2)  # the correct model at [q1, v1], [q2, v2]
    np.testing.assert_allclose(slip[:6], swapped[:6], rtol=1e-15)  # M and C
    # G: lc2 where lc1 belongs, p4' - p4 = m1 (lc2 - lc1).
    dp4 = 2.0 * (0.155 - 0.175)
    np.testing.assert_allclose(slip[6], swapped[6] + dp4 * P.g * np.cos(q1), rtol=1e-14)


def test_printed_digits():
    assert printed_unit(0.0033) == pytest.approx(1e-4)
    assert printed_unit(6.85e-05) == pytest.approx(1e-7)
    assert matches_printed(0.04328779, 0.0432)  # printed truncated
    assert matches_printed(0.00058058582, 0.000581)  # printed rounded
    assert not matches_printed(0.00024283852, 0.000248)
    assert not matches_printed(0.0434, 0.0432)


def test_centres_file_errors(tmp_path):
    with pytest.raises(ParameterError, match="no such centres file"):
        load_centers(tmp_path / "none.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("# a comment\n1,2,3\n")
    with pytest.raises(ParameterError, match=r"6 columns.*shape \(1, 3\)"):
        load_centers(bad)
    bad.write_text("1,2,x,4,5,6\n")
    with pytest.raises(ParameterError, match="not a CSV of numbers"):
        load_centers(bad)


def test_published_centres_reproduce_table_one():
    """All 16 numbers to the printed digits, but RBFNN-O MAAE_2 (0.000243 vs 0.000248)."""
    centers = load_centers(shared_paper_file("published_hidden_nodes.csv"))
    rep = replay(centers, jobs=2)
    ok = match_report(rep.metrics)
    misses = [
        (r, k, j) for r, m in ok.items() for k, v in m.items() for j, x in enumerate(v) if not x
    ]
    assert misses == [("RBFNN-O", "MAAE", 1)], rep.metrics
    assert rep.metrics["RBFNN-O"]["MAAE"][1] == pytest.approx(0.000243, abs=1e-6)


def test_fresh_kmeans_centres():
    """Without the published centres RBFNN-O lies within 25 % of the printed row (the other
    rows do not depend on the centres, so they match as in the test above)."""
    rep = replay(None, rows=("RBFNN-O",))
    for k in ("MAAE", "MATE"):
        rel = np.abs(np.array(rep.metrics["RBFNN-O"][k]) / PUBLISHED["RBFNN-O"][k] - 1)
        assert rel.max() < 0.25, (k, rep.metrics["RBFNN-O"][k])


def test_published_cli_writes_the_same_schema(tmp_path, capsys):
    out = tmp_path / "pub"
    centers = tmp_path / "centers.csv"
    z = np.random.default_rng(0).uniform(-1, 1, (20, 6))
    np.savetxt(centers, z, delimiter=",", header="20 centres, one a row")
    assert (
        main(
            [
                "paper",
                "--published",
                "--duration",
                "100",  # the replay's index window, the shortest run it takes
                "--out",
                str(out),
                "--quiet",
                "--jobs",
                "1",
                "--centers",
                str(centers),
            ]
        )
        == 0
    )
    doc = json.loads((out / "results.json").read_text())
    assert doc["mode"] == "published"
    assert set(doc["controllers"]) == {"PID", "MBFF", "RBFNN-L", "RBFNN-O"}
    assert len(doc["controllers"]["MBFF"]["MATE"]) == 2
    assert set(doc["correct_physics"]) == set(doc["controllers"])
    text = capsys.readouterr().out
    assert "(replayed)" in text and "(correct physics)" in text


def test_replay_refuses_unknown_differences():
    with pytest.raises(ParameterError, match="unknown difference"):
        replay(np.zeros((20, 6)), fix=["no_such_slip"], duration=1.0)


def test_centres_file_errors_name_the_real_cause(tmp_path):
    bad = tmp_path / "nan.csv"
    bad.write_text("# a comment\n0,0,0,0,0,0\n1,nan,0,0,0,0\n")
    with pytest.raises(ParameterError, match=r"centre 2 .*column 2 \(q_d2\) is nan; expected fin"):
        load_centers(bad)
    with pytest.raises(ParameterError, match="is a directory; expected a CSV file"):
        load_centers(tmp_path)


def test_replay_refuses_a_run_shorter_than_its_window():
    with pytest.raises(ParameterError, match=r"'duration' .* at least 100 s.*Got 50 instead"):
        replay(np.zeros((20, 6)), duration=50.0)
    with pytest.raises(ParameterError, match=r"at least 10 s"):
        replay(np.zeros((20, 6)), fix=["signed_max_100s"], duration=5.0)
