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
    monkeypatch.setattr(
        speed, "controller_latency", lambda robot, **kw: np.array([5.0, 6.0, 7.0, 40.0])
    )
    out = tmp_path / "speed.json"
    assert (
        main(
            [
                "bench",
                "speed",
                "--rounds",
                "1",
                "--seconds",
                "0.05",
                "--batch",
                "4",
                "--no-paper",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    fig = json.loads(out.read_text())
    for key in (
        "aba_us",
        "step_rk4_us",
        "step_ratio_rk4",
        "step_euler_us",
        "controller_p50_us",
        "controller_p99_us",
        "batch_speedup_4",
    ):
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


def test_bench_scaling_rows_nodes_and_feasibility(tmp_path):
    import csv

    out = tmp_path / "scal"
    # A budget of 100 KiB: the 3-level lattice fits at n = 2 (729 nodes) but not at n = 3.
    args = ["bench", "scaling", "--dofs", "2,3", "--arms", "", "--periods", "0.1"]
    assert main(args + ["--budget-gib", str(100 / 2**20), "--out", str(out)]) == 0
    rows = {(int(r["n"]), r["scheme"]): r for r in csv.DictReader(open(out / "scaling.csv"))}
    assert sorted(rows) == [(n, s) for n in (2, 3) for s in ("kmeans20", "kmeans50", "lattice3")]
    for (n, scheme), r in rows.items():
        nodes = {"kmeans20": 20, "kmeans50": 50, "lattice3": 3 ** (3 * n)}[scheme]
        assert int(r["nodes"]) == nodes  # K-means flat in n, the lattice 3^(3n)
        assert int(r["memory_bytes"]) == nodes * 4 * n * 8
        feasible = not (scheme == "lattice3" and n == 3)
        assert (r["feasible"] == "True") == feasible
        measured = [float(r[k]) for k in ("step_us", "controller_us", "mate_max")]
        assert all(np.isfinite(measured)) == feasible
        assert 0 < float(r["amplitude"]) <= 1.0
    md = (out / "scaling.md").read_text()
    assert "| chain3 | 3 |" in md and "grows as n^" in md
    assert (out / "scaling_nodes.png").stat().st_size > 0 and (out / "scaling_cost.png").exists()
