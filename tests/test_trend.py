"""MATE period by period and the verdict on a run: converged, still learning, or drifting."""

from __future__ import annotations

import numpy as np

from rbfnn.metrics import DRIFT_FACTOR, mate_by_period, trend


def test_mate_by_period_is_the_max_over_each_full_period():
    dt, T = 0.01, 1.0
    t = np.arange(int(3.5 / dt)) * dt  # 3.5 periods: three full ones
    e = np.c_[np.sin(7 * t) * np.exp(-t), np.cos(3 * t)]
    by = np.array(mate_by_period(t, e, T))
    assert by.shape == (3, 2)
    for j in range(3):
        inside = (t >= j * T - 1e-9) & (t < (j + 1) * T - 1e-9)
        np.testing.assert_array_equal(by[j], np.abs(e[inside]).max(axis=0))
    assert mate_by_period(t[:50], e[:50], T) == []


def test_trend_verdicts():
    flat = [[1e-3, 2e-4]] * 10
    assert trend(flat).state == "converged"
    falling = [[10.0**-k, 1e-4] for k in np.linspace(1, 3, 10)]
    assert trend(falling).state == "learning"
    rising = [[1e-3, 2e-4]] * 5 + [[1e-3, 2e-4 * DRIFT_FACTOR * 1.1]]
    verdict = trend(rising)
    assert verdict.state == "drifting" and verdict.drifting == [1]
    # A joint far below the worst that moves is not a drift of the run.
    quiet = [[1e-3, 1e-6]] * 5 + [[1e-3, 1e-6 * DRIFT_FACTOR * 2]]
    assert trend(quiet).state == "converged"
    assert trend([[1.0]] * 2).state == "short"


def test_run_reports_its_trend(paper_robot, paper_traj):
    from rbfnn.experiment import ExperimentConfig, build

    exp = build(ExperimentConfig(robot="paper_2dof", controller="pd",
                                 duration=3.2 * paper_traj.period, rate=200))  # fmt: skip
    doc = exp.metrics_doc(exp.run())
    assert len(doc["MATE_by_period"]) == 3 and doc["period_s"] == exp.trajectory.period
    assert doc["trend"]["state"] in ("converged", "learning")  # PD: nothing to drift


def test_a_run_at_its_noise_floor_is_not_drifting():
    # 160 periods of a MATE at its floor: 5 % scatter from period to period and +1 % over the
    # run (UR5 under 1e-4 rad of noise). Its best period is its luckiest draw, not a level.
    n = 160
    slope = 1e-4 * (1 + 0.01 * np.arange(n) / n)[:, None]
    for seed in range(5):
        scatter = 1 + 0.05 * np.random.default_rng(seed).standard_normal((n, 1))
        assert trend((slope * scatter).tolist()).state == "converged"
    # The same scatter about a rise to three times the start is a drift.
    rise = 1e-4 * (1 + 2 * np.arange(n) / n)[:, None]
    scatter = 1 + 0.05 * np.random.default_rng(0).standard_normal((n, 1))
    assert trend((rise * scatter).tolist()).state == "drifting"


def test_scatter_that_wanders_over_periods_is_rarely_a_drift():
    # The floor of a hobby servo arm: periods scatter by 10 % with a lag-one correlation of
    # 0.8, so the period-to-period changes see under half the scatter (a rule on them alone
    # calls 47 % of such runs drifting). Against the periods' spread about their line, at most
    # a tenth do; a rise to 1.5 times over the last fifth of the run still drifts.
    n, rho = 160, 0.8
    drifts = 0
    for seed in range(100):
        rng = np.random.default_rng(seed)
        x = np.empty(n)
        x[0] = rng.standard_normal()
        for i in range(1, n):
            x[i] = rho * x[i - 1] + np.sqrt(1 - rho**2) * rng.standard_normal()
        drifts += trend((1e-4 * (1 + 0.1 * x))[:, None].tolist()).state == "drifting"
    assert drifts <= 10
    u = np.arange(n) / n
    late = 1 + 0.5 * np.clip((u - 0.8) / 0.2, 0, 1)
    scatter = 1 + 0.05 * np.random.default_rng(0).standard_normal(n)
    assert trend((1e-4 * late * scatter)[:, None].tolist()).state == "drifting"
