"""``rbfnn bench``: the speed figures have their documented keys and physical bounds."""

from __future__ import annotations

import json

import numpy as np
import pytest
import rbfnn
from rbfnn.bench.speed import aba_us, step_us
from rbfnn.cli import main


def test_a_step_costs_at_least_its_four_aba_calls():
    robot = rbfnn.robots.load("paper_2dof")
    a = min(aba_us(robot) for _ in range(3))
    s = step_us(robot, "pd", seconds=0.2)
    assert s > 4 * a * 0.9  # the four ABA calls of RK4 are a floor (10 % for timer noise)


def test_bench_speed_json(tmp_path, monkeypatch):
    import rbfnn.bench.speed as speed

    # A tiny configuration: the point is the shape of the output, not the figures.
    monkeypatch.setattr(speed, "controller_latency",
                        lambda robot, **kw: np.array([5.0, 6.0, 7.0, 40.0]))
    out = tmp_path / "speed.json"
    assert main(["bench", "speed", "--rounds", "1", "--seconds", "0.05", "--batch", "4",
                 "--no-paper", "--json", str(out)]) == 0
    fig = json.loads(out.read_text())
    for key in ("aba_us", "step_rk4_us", "step_ratio_rk4", "step_euler_us",
                "controller_p50_us", "controller_p99_us", "batch_speedup_4"):
        assert np.isfinite(fig[key]) and fig[key] > 0, key
    assert fig["step_ratio_rk4"] > 0.9


def test_mujoco_peer_integrates_the_same_dynamics():
    mujoco = pytest.importorskip("mujoco")
    from rbfnn.bench.mujoco_peer import mjcf_from_model

    for name in ("paper_2dof", "ur5"):
        r = rbfnn.robots.load(name)
        m = mujoco.MjModel.from_xml_string(mjcf_from_model(r.model))
        d = mujoco.MjData(m)
        rng = np.random.default_rng(1)
        q, v, tau = r.random_configuration(rng), rng.normal(size=r.nv), rng.normal(size=r.nv)
        d.qpos[:], d.qvel[:], d.ctrl[:] = q, v, tau
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qacc, r.aba(q, v, tau), atol=1e-8)
