"""Recorded joint trajectories: read, made periodic, smoothed, and refused when they do not fit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rbfnn.cli import main
from rbfnn.errors import ParameterError
from rbfnn.robots import load
from rbfnn.trajectories.checked import checked_reference
from rbfnn.trajectories.recorded import RecordedTrajectory, detect_period, load_samples


@pytest.fixture(scope="module")
def ur5():
    return load("ur5")


@pytest.fixture(scope="module")
def original(ur5):
    return checked_reference(ur5).trajectory  # above its floor: rbfnn run takes it


def _write_csv(path, robot, t, q, names=None):
    names = names or [robot.velocity_joint(i) for i in range(robot.nv)]
    rows = [",".join(["t", *names])]
    rows += [",".join(f"{x:.9g}" for x in (tk, *qk)) for tk, qk in zip(t, q, strict=True)]
    path.write_text("\n".join(rows) + "\n")
    return path


def _samples(original, rate=100.0, noise=1e-4, cycles=1, seed=0):
    """One cycle (or several) of the original at ``rate``, with white noise."""
    t = np.arange(0.0, cycles * original.period, 1.0 / rate)
    q = original.evaluate(t)[0]
    return t, q + np.random.default_rng(seed).normal(0.0, noise, q.shape)


def test_one_noisy_cycle_gives_the_original_back(ur5, original, tmp_path):
    t, q = _samples(original)
    path = _write_csv(tmp_path / "cycle.csv", ur5, t, q)
    ref = RecordedTrajectory.from_file(path, ur5)
    assert ref.period == pytest.approx(original.period, abs=1e-3)
    grid = np.linspace(0.0, ref.period, 3000, endpoint=False)
    q_r, _, a_r = ref.evaluate(grid)
    q_o, _, a_o = original.evaluate(grid)
    assert np.max(np.abs(q_r - q_o)) < 1e-3
    # The acceleration is the motion's, not the noise's: 1e-4 rad at 100 Hz differenced twice
    # would be 2 rad/s^2.
    assert np.max(np.abs(a_r - a_o)) < 0.1 * np.max(np.abs(a_o))
    np.testing.assert_allclose(ref.sigma, 1e-4, rtol=0.3)  # the noise, estimated
    # Continuous across the period's end, position to acceleration.
    e = 1e-9
    for k in range(3):
        np.testing.assert_allclose(ref.evaluate([ref.period - e])[k], ref.evaluate([e])[k],
                                   atol=1e-5)  # fmt: skip


def test_several_cycles_and_a_numpy_file(ur5, original, tmp_path):
    t, q = _samples(original, cycles=3, seed=1)
    assert detect_period(t, q) == pytest.approx(original.period, abs=2e-3)
    path = tmp_path / "three.npy"
    np.save(path, np.column_stack([t, q]))
    ref = RecordedTrajectory.from_file(path, ur5)
    grid = np.linspace(0.0, ref.period, 1000, endpoint=False)
    assert np.max(np.abs(ref.evaluate(grid)[0] - original.evaluate(grid)[0])) < 1e-3
    # Noise-free samples at a given period and no smoothing: the spline interpolates them.
    t, q = _samples(original, noise=0.0)
    exact = RecordedTrajectory(t, q, period=original.period, smoothing=0.0)
    assert np.max(exact.residual) < 1e-12


def test_columns_in_any_order_and_bad_files_named(ur5, original, tmp_path):
    t, q = _samples(original)
    names = [ur5.velocity_joint(i) for i in range(ur5.nv)]
    shuffled = _write_csv(tmp_path / "shuffled.csv", ur5, t, q[:, ::-1], names[::-1])
    np.testing.assert_array_equal(load_samples(shuffled, ur5)[1], load_samples(
        _write_csv(tmp_path / "ordered.csv", ur5, t, q), ur5)[1])  # fmt: skip
    wrong = _write_csv(tmp_path / "wrong.csv", ur5, t, q, [*names[:-1], "gripper"])
    with pytest.raises(ParameterError, match=r"missing wrist_3_joint; not joints of the arm: gr"):
        load_samples(wrong, ur5)
    with pytest.raises(ParameterError, match="no such file"):
        load_samples(tmp_path / "none.csv", ur5)
    uneven = _write_csv(tmp_path / "uneven.csv", ur5, t**1.01, q)
    with pytest.raises(ParameterError, match="even steps"):
        load_samples(uneven, ur5)


def test_the_cli_runs_a_recorded_file_and_refuses_bad_columns(ur5, original, tmp_path, capsys):
    t, q = _samples(original)
    good = _write_csv(tmp_path / "good.csv", ur5, t, q)
    assert main(["run", "--robot", "ur5", "--trajectory", str(good), "--duration", "7",
                 "--quiet", "--out", str(tmp_path / "run")]) == 0  # fmt: skip
    assert "RecordedTrajectory" in capsys.readouterr().out
    config = json.loads((tmp_path / "run" / "run.json").read_text())["config"]
    assert config["trajectory"] == str(good)
    names = [ur5.velocity_joint(i) for i in range(ur5.nv)]
    bad = _write_csv(tmp_path / "bad.csv", ur5, t, q, ["shoulder", *names[1:]])
    code = main(["run", "--robot", "ur5", "--trajectory", str(bad), "--duration", "1",
                 "--quiet", "--out", str(tmp_path / "bad")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "bad.csv" in err and "header" in err
