"""``rbfnn bench``: the speed figures have their documented keys and physical bounds."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rbfnn
from rbfnn.cli import main


def test_bench_speed_json(tmp_path, monkeypatch):
    import rbfnn.bench.speed as speed

    # A tiny configuration: the point is the shape of the output, not the figures.
    monkeypatch.setattr(
        speed, "controller_latency", lambda robot, **kw: np.array([5.0, 6.0, 7.0, 40.0])
    )
    monkeypatch.setattr(
        speed, "update_latency", lambda robot, fifo=False, **kw: (np.array([5.0, 9.0]), "default")
    )
    monkeypatch.setattr(
        speed, "floor_latency", lambda length, **kw: np.array([length, length + 2.0])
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
    # The update's figures: measured under the default scheduling; under SCHED_FIFO None
    # where the OS did not grant it (as the stub says), never a made-up figure.
    assert fig["update_p50_us"] == 7.0 and fig["update_fifo_p50_us"] is None
    assert fig["details"]["update"]["fifo"]["policy"] == "default"
    # The machine's floor beside the default case: a spin of its p50, none where not granted.
    assert fig["details"]["update"]["default"]["floor_p999_us"] == pytest.approx(8.998)
    assert fig["update_fifo_floor_p999_us"] is None
    from rbfnn.bench.peers import installed_peers

    peers = fig["details"].get("peers", {})
    assert sorted(peers) == sorted(installed_peers())
    for v in peers.values():
        assert v["step_us"] > 0 and v["rbfnn_ratio"] > 0 and v["four_aba_ratio"] > 0


def test_the_floor_spins_at_least_its_length():
    from rbfnn.bench.speed import floor_latency

    lat = floor_latency(200.0, calls=20, paced=False)
    assert lat.shape == (20,) and np.all(lat >= 200.0)


def _random_state(r):
    rng = np.random.default_rng(1)
    return r.random_configuration(rng), rng.normal(size=r.nv), rng.normal(size=r.nv)


def test_mujoco_peer_integrates_the_same_dynamics():
    mujoco = pytest.importorskip("mujoco")
    from rbfnn.bench.peer_models import mjcf_from_model

    for name in ("paper_2dof", "ur5"):
        r = rbfnn.robots.load(name)
        m = mujoco.MjModel.from_xml_string(mjcf_from_model(r.model))
        d = mujoco.MjData(m)
        q, v, tau = _random_state(r)
        d.qpos[:], d.qvel[:], d.ctrl[:] = q, v, tau
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qacc, r.aba(q, v, tau), rtol=0, atol=1e-8)


def test_drake_peer_integrates_the_same_dynamics():
    pytest.importorskip("pydrake")
    from rbfnn.bench.peers import drake_plant

    for name in ("paper_2dof", "ur5"):
        r = rbfnn.robots.load(name)
        plant = drake_plant(r, 0.0)
        ctx = plant.CreateDefaultContext()
        q, v, tau = _random_state(r)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        plant.get_applied_generalized_force_input_port().FixValue(ctx, tau)
        qdd = plant.EvalTimeDerivatives(ctx).CopyToVector()[r.nv :]
        np.testing.assert_allclose(qdd, r.aba(q, v, tau), rtol=0, atol=1e-8)


@pytest.mark.parametrize(
    "key, tol",
    # MuJoCo's RK4 is rbfnn's RK4; Drake's RK3 is one order lower; its discrete plant is a
    # first-order implicit step, so 1 ms steps leave it about 3e-4 rad away after 0.5 s.
    [("mujoco_rk4", 1e-10), ("drake_rk3", 1e-8), ("drake_discrete", 2e-3)],
)
def test_each_peer_loop_closes_the_same_loop_as_rbfnn(key, tol):
    from rbfnn.bench.peers import PEERS, peer_run
    from rbfnn.bench.reference import reference_for

    pytest.importorskip(PEERS[key][0])
    r = rbfnn.robots.load("ur5")
    # rbfnn's tick k holds the state at t = k dt, so tick 500 is the peers' end after 0.5 s.
    res = rbfnn.simulate(r, "pd", reference_for(r), duration=0.501, control_dt=1e-3)
    us, q = peer_run(key, r, seconds=0.5)
    assert us > 0
    np.testing.assert_allclose(q, res.q[500], rtol=0, atol=tol)
    assert np.abs(q - res.q[0]).max() > 5 * max(tol, 2e-3)  # the arm moved well past tol


def test_bench_scaling_rows_nodes_and_feasibility(tmp_path):
    import csv

    out = tmp_path / "scal"
    # A budget of 100 KiB: the 3-level lattice fits at n = 2 (729 nodes) but not at n = 3.
    args = ["bench", "scaling", "--dofs", "2,3", "--arms", "", "--periods", "0.1", "--jobs", "2"]
    assert main(args + ["--budget-gib", str(100 / 2**20), "--out", str(out)]) == 0
    rows = {(int(r["n"]), r["scheme"]): r for r in csv.DictReader(open(out / "scaling.csv"))}
    schemes = ("kmeans20", "kmeans50", "lattice3", "lhs50", "random50")
    assert sorted(rows) == [(n, s) for n in (2, 3) for s in schemes]
    for (n, scheme), r in rows.items():
        nodes = 3 ** (3 * n) if scheme == "lattice3" else int(scheme[-2:])
        assert int(r["nodes"]) == nodes  # K-means flat in n, the lattice 3^(3n)
        assert int(r["memory_bytes"]) == nodes * 4 * n * 8
        feasible = not (scheme == "lattice3" and n == 3)
        assert (r["feasible"] == "True") == feasible
        measured = [float(r[k]) for k in ("step_us", "controller_us", "mate_max")]
        assert all(np.isfinite(measured)) == feasible
        assert 0 < float(r["amplitude"]) <= 1.0
        if feasible:  # each feasible scheme also at the best width of its sweep
            assert float(r["sigma"]) > 0 and float(r["best_sigma"]) > 0
            assert np.isfinite(float(r["mate_best"]))
    md = (out / "scaling.md").read_text()
    assert "| chain3 | 3 |" in md and "grows as n^" in md
    assert (out / "scaling_nodes.png").stat().st_size > 0 and (out / "scaling_cost.png").exists()


#: The columns of a scaling row that are not timings: the same whatever runs them.
LEARNED = ("n", "scheme", "nodes", "memory_bytes", "mate_max", "sigma", "best_sigma",
           "mate_best", "feasible", "robot", "amplitude", "ticks")  # fmt: skip


def test_bench_scaling_rows_are_the_same_on_workers_and_in_one_process(monkeypatch):
    import rbfnn.bench.scaling as scaling

    # With these thresholds the 729-node lattice takes a large scheme's path (set up, probed
    # and, within the time budget, learned in the parent, with no width sweep) and the 20
    # K-means nodes a small one's (learned on a worker, at two widths; timed in the parent).
    monkeypatch.setattr(scaling, "PROBE_NODES", 100)
    monkeypatch.setattr(scaling, "SWEEP_NODES", 50)
    schemes = ("kmeans20", "lattice3")
    rows = scaling.run_scaling(
        [2], arms=(), schemes=schemes, periods=0.2, jobs=2, log=lambda s: None
    )
    robot = rbfnn.robots.chain(2, seed=0)
    for scheme, row in zip(schemes, rows, strict=True):
        alone = scaling.scaling_row(robot, scheme, periods=0.2, rate=1000.0, budget=2**30)
        for key in LEARNED:
            assert row[key] == alone[key] or (np.isnan(row[key]) and np.isnan(alone[key])), key
        assert row["kmeans_s"] > 0 and row["step_us"] > 0 and row["controller_us"] > 0
    kmeans, lattice = rows
    assert np.isfinite(kmeans["best_sigma"]) and np.isnan(lattice["best_sigma"])
    assert lattice["ticks"] > scaling.PROBE_TICKS and np.isfinite(lattice["mate_max"])


def test_bench_scaling_jobs_must_be_positive(tmp_path, capsys):
    args = ["bench", "scaling", "--dofs", "2", "--jobs", "0", "--out", str(tmp_path / "s")]
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "argument --jobs: expected a positive integer, got '0'" in err
    assert not (tmp_path / "s").exists()


def test_robustness_script_runs_rbfnn_runs_and_rewrites_its_page(tmp_path):
    """benchmarks/robustness.py on tiny durations: a batch of one arm and loop gives the runs
    of ``rbfnn run`` with that loop's options, and --doc rewrites the page between markers."""
    import importlib.util
    from pathlib import Path

    from rbfnn.experiment import ExperimentConfig, build

    path = Path(__file__).parents[1] / "benchmarks" / "robustness.py"
    spec = importlib.util.spec_from_file_location("robustness", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rows = [c for c in bench.CONTROLLERS if c[0] in ("PD", "RBFNN-O")]
    got = bench.run_group("paper_2dof", "noise", rows, 0.2, False, lambda s: None)
    # SO-101's gains under the hobby loop, its servos unknown to the model, are lowered for its
    # lag: a batch must be set up for it as rbfnn run's single run is.
    got += bench.run_group("so101", "hobby-unknown", rows, 0.2, False, lambda s: None)
    got += bench.run_group("paper_2dof", "industrial-model", rows[:1], 0.2, False, lambda s: None)
    noise = {"position_noise": 1e-4, "velocity": "diff:100"}
    unknown = {"profile": "hobby", "model_armature": 0.0, "armature": 0.012}
    loops = [("paper_2dof", noise)] * 2 + [("so101", unknown)] * 2
    loops += [("paper_2dof", {"profile": "industrial", "armature": 0.0, "model_armature": 0.02})]
    for rec, (_, name, _), (arm, loop) in zip(got, rows * 2 + rows[:1], loops, strict=True):
        exp = build(ExperimentConfig(robot=arm, controller=name, duration=0.2, **loop))
        np.testing.assert_allclose(rec["MATE"], exp.metrics(exp.run())["MATE"], rtol=1e-9)

    doc = tmp_path / "page.md"
    doc.write_text("before\n<!-- tables -->\nOLD TABLES\n<!-- tables -->\nafter\n")
    out = tmp_path / "out"
    args = ["--arms", "paper_2dof", "--loops", "ideal,slew", "--rows", "PD,RBFNN-O",
            "--duration", "0.2", "--long-duration", "0.3", "--long-arms", "paper_2dof",
            "--jobs", "1", "--out", str(out), "--doc", str(doc)]  # fmt: skip
    assert bench.main(args) == 0
    page = doc.read_text()
    assert page.startswith("before\n<!-- tables -->\n")
    assert page.endswith("<!-- tables -->\nafter\n")
    assert "| slew: effort limit in 10 ms | " in page and "OLD TABLES" not in page
    runs = json.loads((out / "results.json").read_text())["runs"]
    slew = next(r for r in runs if r["loop"] == "slew")
    assert slew["settings"]["slew"] == [5000.0, 5000.0]  # the 50 N m effort limit in 10 ms
    (long,) = [r for r in runs if r["duration"] == 0.3]
    assert long["row"] == "RBFNN-O" and len(long["learned"]["max|W|"]) == len(long["t_state"])


def test_references_script_measures_each_kind_and_rewrites_its_page(tmp_path):
    """benchmarks/references.py on a tiny run: tool paths, a recorded cycle and a waypoint cycle
    on one arm, the same runs as rbfnn run's, and its page rewritten between the markers."""
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / "references.py"
    spec = importlib.util.spec_from_file_location("references", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    doc = tmp_path / "page.md"
    doc.write_text(f"head\n{bench.MARK}\nold\n{bench.MARK}\ntail\n")
    out = tmp_path / "out"
    assert bench.main(["--duration", "0.3", "--arms", "ur5", "--jobs", "1", "--out", str(out),
                       "--doc", str(doc)]) == 0  # fmt: skip
    page = doc.read_text()
    assert page.startswith("head\n") and page.endswith("tail\n") and "old" not in page
    assert "| ur5 | tool0 | circle |" in page and "Tool points" in page
    record = json.loads((out / "references.json").read_text())
    assert record["recordings"][0]["error"] < 1e-3
    from rbfnn.experiment import ExperimentConfig, build

    exp = build(ExperimentConfig(robot="ur5", controller="pd", trajectory="circle", period=4.0,
                                 duration=0.3))  # fmt: skip
    pd_circle = next(r for r in record["runs"] if (r["shape"], r["controller"]) == ("circle", "pd"))
    assert pd_circle["mate"] == pytest.approx(max(exp.metrics(exp.run())["MATE"]), rel=1e-12)
