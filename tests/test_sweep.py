"""Sweeps: local workers and a Dask LocalCluster, written as they finish, resumable."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import rbfnn
from rbfnn.errors import ParameterError
from rbfnn.plots import sweep_heatmap
from rbfnn.sweep import load_spec, run_sweep, spec_from_dict

SPEC = """
[experiment]
robot = "paper_2dof"
controller = "rbfnn-o"
trajectory = "paper"
duration = {duration}
rate = 100.0
[experiment.params]
K1 = [10.0, 6.0]
K2 = [3.0, 1.8]
n_init = 1
[grid]
m = [5, 10]
sigma = [0.9, 1.3]
gamma = {gammas}
"""


def write_spec(tmp_path: Path, duration: float = 4.0, gammas: str = "[6.0]") -> Path:
    p = tmp_path / "sweep.toml"
    p.write_text(SPEC.format(duration=duration, gammas=gammas))
    return p


def test_local_sweep_writes_runs_summary_and_heatmap(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    out = tmp_path / "out"
    recs = run_sweep(spec, out, jobs=2, progress=False, log=lambda s: None, heatmap=sweep_heatmap)
    assert len(recs) == 4 and all(r["status"] == "success" for r in recs)
    assert len(list((out / "runs").glob("*.json"))) == 4
    lines = (out / "summary.csv").read_text().splitlines()
    assert lines[0].startswith("id,m,sigma,gamma,status,mate_max")
    assert len(lines) == 5
    assert (out / "heatmap.png").stat().st_size > 5000
    # Started again: nothing to run, the same summary.
    before = (out / "summary.csv").read_text()
    msgs = []
    run_sweep(spec, out, jobs=2, progress=False, log=msgs.append)
    assert "0 to run" in msgs[0]
    assert (out / "summary.csv").read_text() == before


def test_a_batched_sweep_gives_the_records_of_one_run_per_task(tmp_path):
    spec = load_spec(write_spec(tmp_path, gammas="[3.0, 6.0]"))
    spec.grid["m"] = [5, 10, 100000]  # more nodes than samples: a setup error inside a batch
    one = run_sweep(spec, tmp_path / "one", jobs=1, progress=False, log=lambda s: None)
    both = run_sweep(spec, tmp_path / "both", jobs=2, batch=4, progress=False, log=lambda s: None)
    assert len(one) == len(both) == 12 and [r["id"] for r in one] == [r["id"] for r in both]
    assert sorted({r.get("batch") for r in both}) == [4]  # 12 runs in 3 batches of 4
    for a, b in zip(one, both, strict=True):
        assert a["status"] == b["status"] and a["message"] == b["message"]
        if a["status"] == "success":
            for k in ("MATE", "MAAE", "RMS"):
                np.testing.assert_allclose(b["metrics"][k], a["metrics"][k], rtol=1e-9)
    assert sum(r["status"] == "error" for r in both) == 4
    assert all("exceeds the" in r["message"] for r in both if r["status"] == "error")


def test_a_batch_that_cannot_run_records_each_runs_own_error():
    from rbfnn.sweep import run_point, run_points

    base = {"robot": "paper_2dof", "controller": "pid", "rate": 100.0}
    bad = [dict(base, duration=0.001), dict(base, duration=0.001, params={"KI": 0.1})]
    recs = run_points(bad)
    assert [r["status"] for r in recs] == ["error", "error"]
    assert [r["message"] for r in recs] == [run_point(c)["message"] for c in bad]
    assert "shorter than one control period" in recs[0]["message"]
    # A bad robot: every run of the batch says so, as alone.
    recs = run_points([dict(base, robot="no_such_arm", duration=1.0)] * 2)
    assert all(r["status"] == "error" and "no_such_arm" in r["message"] for r in recs)


def test_batches_group_runs_that_can_step_together():
    from rbfnn.sweep import batches

    todo = [
        (str(i), {"robot": "ur5", "duration": d, "seed": i}) for i, d in enumerate([1, 2, 1, 1])
    ]
    assert [[rid for rid, _ in b] for b in batches(todo, 2)] == [["0", "2"], ["3"], ["1"]]
    assert [len(b) for b in batches(todo, 1)] == [1, 1, 1, 1]


def test_bad_sweep_files(tmp_path):
    with pytest.raises(ParameterError, match="no such sweep file"):
        load_spec(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid\nm = [1]")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_spec(bad)
    with pytest.raises(ParameterError, match="non-empty list"):
        spec_from_dict({"grid": {"m": 3}})
    with pytest.raises(ParameterError, match=r"\[experiment\].*no setting"):
        spec_from_dict({"experiment": {"robt": "ur5"}, "grid": {"m": [1]}})


def _sweep_cmd(spec: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "rbfnn.cli",
        "sweep",
        str(spec),
        "--out",
        str(out),
        "--quiet",
        *extra,
    ]


def _kill_after(cmd: list[str], runs: Path, n: int, timeout: float = 120.0) -> None:
    """Start ``cmd``, SIGKILL its process group once ``n`` run files exist."""
    proc = subprocess.Popen(
        cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    t0 = time.time()
    try:
        while len(list(runs.glob("*.json"))) < n:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            assert time.time() - t0 < timeout
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _resume_and_compare(tmp_path, spec: Path, out: Path, *extra: str) -> None:
    done = {p.name: p.stat().st_ino for p in (out / "runs").glob("*.json")}
    assert 0 < len(done) < 8
    for p in (out / "runs").iterdir():  # no torn file, no stray temporary
        assert p.suffix == ".json" or p.name.startswith(".")
        json.loads(p.read_text()) if p.suffix == ".json" else None
    res = subprocess.run(_sweep_cmd(spec, out, *extra), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"{len(done)} already done" in res.stdout
    after = {p.name: p.stat().st_ino for p in (out / "runs").glob("*.json")}
    assert len(after) == 8
    assert all(after[k] == v for k, v in done.items())  # finished runs were not rewritten
    fresh = tmp_path / "fresh"
    run_sweep(load_spec(spec), fresh, jobs=2, progress=False, log=lambda s: None)
    assert (out / "summary.csv").read_text() == (fresh / "summary.csv").read_text()


def test_local_sweep_killed_and_resumed(tmp_path):
    spec = write_spec(tmp_path, duration=30.0, gammas="[2.0, 6.0]")
    out = tmp_path / "out"
    _kill_after(_sweep_cmd(spec, out, "--jobs", "2"), out / "runs", 2)
    _resume_and_compare(tmp_path, spec, out, "--jobs", "2")


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as c:
        yield c


def test_dask_sweep_killed_and_resumed(tmp_path, cluster):
    spec = write_spec(tmp_path, duration=30.0, gammas="[2.0, 6.0]")
    out = tmp_path / "out"
    addr = cluster.scheduler_address
    _kill_after(_sweep_cmd(spec, out, "--scheduler", addr), out / "runs", 2)
    _resume_and_compare(tmp_path, spec, out, "--scheduler", addr)


def test_dask_retries_a_run_whose_worker_died(tmp_path, cluster):
    import psutil
    from distributed import Client

    spec = load_spec(write_spec(tmp_path, duration=200.0))
    out = tmp_path / "out"
    result: dict = {}
    th = threading.Thread(
        target=lambda: result.update(
            recs=run_sweep(
                spec,
                out,
                scheduler=cluster.scheduler_address,
                retries=2,
                progress=False,
                log=lambda s: None,
            )
        )
    )
    th.start()
    # Kill a worker while it runs a sweep task; Dask reschedules that task on a live worker.
    victim = None
    with Client(cluster.scheduler_address) as client:
        t0 = time.time()
        while victim is None and time.time() - t0 < 60:
            busy = [
                w
                for w, keys in client.processing().items()
                if any(str(k).startswith("rbfnn-") for k in keys)
            ]
            for nanny in cluster.workers.values():
                if nanny.worker_address in busy and nanny.process and nanny.process.process:
                    victim = nanny.process.process.pid
                    break
            time.sleep(0.02)
    assert victim is not None, "no worker was seen running a sweep task"
    psutil.Process(victim).kill()
    th.join(timeout=300)
    assert not th.is_alive()
    recs = result["recs"]
    assert len(recs) == 4 and all(r["status"] == "success" for r in recs)
    assert not psutil.pid_exists(victim) or psutil.Process(victim).status() == "zombie"


def test_dask_sweep_in_batches(tmp_path, cluster):
    spec = load_spec(write_spec(tmp_path, gammas="[3.0, 6.0]"))
    one = run_sweep(spec, tmp_path / "one", jobs=1, progress=False, log=lambda s: None)
    recs = run_sweep(
        spec,
        tmp_path / "dask",
        scheduler=cluster.scheduler_address,
        batch=3,
        progress=False,
        log=lambda s: None,
    )
    assert [r.get("batch") for r in recs].count(3) == 6 and recs[-1]["batch"] == 2  # 3 + 3 + 2
    np.testing.assert_allclose(
        [r["metrics"]["MATE"] for r in recs], [r["metrics"]["MATE"] for r in one], rtol=1e-9
    )


@pytest.mark.parametrize(
    "change, match",
    [
        ({"experiment": {"robot": "ur6"}}, r"robot 'ur6': .*known names"),
        ({"grid": {"mm": [5]}}, r"\[grid\] key 'mm' is neither an experiment setting nor a "
         r"parameter of controller 'rbfnn-o'; its parameters: K1, K2, .*experiment settings:"),
        ({"params": {"foo": 1}}, r"\[experiment.params\] key 'foo' is not a parameter"),
        ({"grid": {"m": [5, 0]}}, r"\[grid\] m = 0: The 'm' parameter of RBFNN"),
        ({"grid": {"rate": [100.0, -1.0]}}, r"\[grid\] rate = -1.0: The 'rate' parameter"),
        ({"grid": {"robot": ["paper_2dof", "nope"]}}, r"robot 'nope'"),
        ({"grid": {"controller": ["rbfnn-o", "pd"]}}, r"\[experiment.params\] key 'n_init' "
         r"is not a parameter of controller 'pd'"),
    ],
)  # fmt: skip
def test_errors_every_point_shares_are_caught_before_any_run(tmp_path, change, match):
    doc = {
        "experiment": {"robot": "paper_2dof", "controller": "rbfnn-o", "duration": 1.0},
        "grid": {"m": [5]},
    }
    doc["experiment"].update(change.get("experiment", {}))
    doc["experiment"]["params"] = {"n_init": 1, **change.get("params", {})}
    doc["grid"].update(change.get("grid", {}))
    with pytest.raises(ParameterError, match=r"^sweep\.toml: " + match):
        spec_from_dict(doc, source="sweep.toml")


def test_cli_refuses_a_sweep_with_an_unknown_robot_before_any_run(tmp_path, capsys):
    from rbfnn.cli import main

    p = tmp_path / "sweep.toml"
    p.write_text('[experiment]\nrobot = "ur6"\nduration = 1.0\n[grid]\nm = [5, 10]\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "sweep.toml: robot 'ur6'" in err
    assert not (tmp_path / "out" / "runs").exists()


def test_no_heatmap_file_when_no_run_has_a_finite_mate(tmp_path):
    spec = load_spec(write_spec(tmp_path, duration=1.0))
    spec.grid["m"] = [100000]  # more nodes than samples: every run fails in its setup
    out = tmp_path / "out"
    out.mkdir()
    (out / "heatmap.png").write_bytes(b"an earlier sweep's")
    msgs = []
    recs = run_sweep(spec, out, jobs=1, progress=False, log=msgs.append, heatmap=sweep_heatmap)
    assert all(r["status"] == "error" for r in recs)
    assert any(m.startswith("no heatmap:") for m in msgs)
    assert not (out / "heatmap.png").exists()


def test_a_urdf_path_only_the_workers_have_is_left_to_them(tmp_path, cluster):
    """On a cluster the URDF may live on the workers' disks: the check leaves it to them."""
    urdf = tmp_path / "on_the_workers" / "arm.urdf"
    doc = {
        "experiment": {"robot": str(urdf), "controller": "pd", "duration": 0.2},
        "grid": {"K2": [1.0, 2.0]},
    }
    with pytest.raises(ParameterError, match="does not exist"):
        spec_from_dict(doc)  # locally, a missing file is an error before any run
    with pytest.warns(UserWarning, match="each run loads it on its worker"):
        spec = spec_from_dict(doc, robots_here=False)
    urdf.parent.mkdir()  # the workers' disk (here the same machine's, after the check)
    urdf.write_text(rbfnn.robots.PAPER_URDF.read_text())
    recs = run_sweep(
        spec, tmp_path / "out", scheduler=cluster.scheduler_address, progress=False,
        log=lambda s: None,
    )  # fmt: skip
    assert [r["status"] for r in recs] == ["success", "success"]


def test_a_diverged_run_is_never_ranked_by_its_partial_metrics(tmp_path):
    """Its few ticks before blowing up have a tiny MATE: summary and heatmap must not use it."""
    from rbfnn.sweep import summary_rows

    spec = spec_from_dict(
        {"experiment": {"robot": "paper_2dof", "controller": "pd"}, "grid": {"K1": [5.0, 1e9]}}
    )
    metrics = {"MATE": [1e-5, 1e-5], "MAAE": [1.0, 1.0], "RMS": [1e-5, 1e-5]}
    records = [
        {"id": "a", "point": {"K1": 5.0}, "status": "success",
         "metrics": {"MATE": [0.07, 0.05], "MAAE": [7.0, 1.0], "RMS": [0.06, 0.04]}},
        {"id": "b", "point": {"K1": 1e9}, "status": "diverged", "metrics": metrics},
    ]  # fmt: skip
    rows = summary_rows(spec, records)
    assert rows[0]["mate_max"] == 0.07 and np.isnan(rows[1]["mate_max"])
    assert "mate_1" not in rows[1]
    assert sweep_heatmap(spec, records, tmp_path / "h.png").stat().st_size > 0


def test_a_sweep_of_tool_paths_reports_the_tool_error(tmp_path):
    """A grid over a circle's radius, batched and not: each run's tool error is its own run's."""
    from rbfnn.experiment import ExperimentConfig, build
    from rbfnn.sweep import summary_csv

    circle = {"robot": "ur5", "controller": "pd", "trajectory": "circle", "period": 2.0,
              "duration": 0.3}  # fmt: skip
    spec = spec_from_dict({"experiment": circle, "grid": {"radius": [0.05, 0.08]}})
    one = run_sweep(spec, tmp_path / "one", jobs=1, progress=False, log=lambda s: None)
    both = run_sweep(spec, tmp_path / "both", jobs=1, batch=2, progress=False, log=lambda s: None)
    for a, b in zip(one, both, strict=True):
        exp = build(ExperimentConfig(robot="ur5", controller="pd", trajectory="circle", period=2.0,
                                     duration=0.3, radius=a["point"]["radius"]))  # fmt: skip
        mm = exp.tool_error(exp.run()) * 1e3
        assert a["metrics"]["tool_error_mm"] == pytest.approx(mm, rel=1e-9)
        assert b["metrics"]["tool_error_mm"] == pytest.approx(mm, rel=1e-9)
    assert "tool_error_mm" in summary_csv(spec, one).splitlines()[0]
