"""Renamed parameters and positional calls keep working for one release, with a warning."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import rbfnn
from rbfnn.batch import simulate_batch
from rbfnn.experiment import ExperimentConfig, build

DT = 0.01


def _times(**kw):
    seen = []
    kw.setdefault("control_dt", DT)
    return seen, dict(callback=lambda t, q, qd: seen.append(round(t, 9)), **kw)


# --------------------------------------------------------------------------- the simulation
def test_callback_dt_is_in_seconds_whatever_the_control_rate(paper_robot, paper_traj):
    for dt in (0.01, 0.002):
        seen, kw = _times(control_dt=dt, callback_dt=0.1)
        rbfnn.simulate(paper_robot, "pd", paper_traj, 0.5, **kw)
        assert seen == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    seen, kw = _times(callback_dt=1e-6)  # below one tick: every tick
    rbfnn.simulate(paper_robot, "pd", paper_traj, 0.05, **kw)
    assert len(seen) == 5


@pytest.mark.parametrize("entry", ["simulate", "simulate_batch", "Experiment.run"])
def test_callback_every_in_ticks_still_works_with_a_warning(entry, paper_robot, paper_traj):
    new, kw_new = _times(callback_dt=5 * DT)
    old, kw_old = _times(callback_every=5)
    if entry == "simulate":
        rbfnn.simulate(paper_robot, "pd", paper_traj, 0.3, **kw_new)
        with pytest.warns(DeprecationWarning, match="'callback_every' parameter of simulate"):
            rbfnn.simulate(paper_robot, "pd", paper_traj, 0.3, **kw_old)
    elif entry == "simulate_batch":
        simulate_batch(paper_robot, ["pd"], paper_traj, 0.3, **kw_new)
        with pytest.warns(DeprecationWarning, match="use 'callback_dt'"):
            simulate_batch(paper_robot, ["pd"], paper_traj, 0.3, **kw_old)
    else:
        exp = build(ExperimentConfig(robot="paper_2dof", controller="pd", duration=0.3, rate=100))
        for kw in (kw_new, kw_old):
            kw.pop("control_dt")
        exp.run(**kw_new)
        with pytest.warns(DeprecationWarning, match="'callback_every' parameter of Experiment"):
            exp.run(**kw_old)
    assert old == new == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2, 0.25])


def test_callback_every_and_callback_dt_together_are_refused(paper_robot, paper_traj):
    with pytest.raises(rbfnn.ParameterError, match="deprecated name of 'callback_dt'"):
        rbfnn.simulate(paper_robot, "pd", paper_traj, 0.1, callback_every=2, callback_dt=0.5)
    with pytest.raises(rbfnn.ParameterError, match="'callback_every' parameter of simulate must"):
        with pytest.warns(DeprecationWarning):
            rbfnn.simulate(paper_robot, "pd", paper_traj, 0.1, callback_every=0)


def test_the_warning_names_the_caller_s_line(paper_robot, paper_traj):
    with pytest.warns(DeprecationWarning) as record:
        rbfnn.simulate(paper_robot, "pd", paper_traj, 0.02, control_dt=DT, callback_every=1)
    assert record[0].filename == __file__


def test_both_entries_raise_on_divergence_by_default(paper_robot, paper_traj):
    defaults = {
        f.__name__: inspect.signature(f).parameters["on_divergence"].default
        for f in (rbfnn.simulate, simulate_batch, rbfnn.experiment.Experiment.run)
    }
    assert set(defaults.values()) == {"raise"}, defaults
    wild = rbfnn.PDController([1e5, 1e5], [1e5, 1e5])
    with pytest.raises(rbfnn.SimulationDiverged) as info:
        rbfnn.simulate(paper_robot, wild, paper_traj, 1.0, control_dt=DT)
    assert info.value.result.status == "diverged"
    ctrls = ["pd", rbfnn.PDController([1e5, 1e5], [1e5, 1e5])]
    with pytest.raises(rbfnn.SimulationDiverged) as info:
        simulate_batch(paper_robot, ctrls, paper_traj, 1.0, control_dt=DT)
    assert [r.status for r in info.value.result] == ["success", "diverged"]
    assert np.isfinite(info.value.result[0].q).all() and len(info.value.result[0]) == 100


# --------------------------------------------------------------------------- controllers
def _run(robot, traj, ctrl):
    return rbfnn.simulate(robot, ctrl, traj, 0.5, control_dt=DT)


def test_ctc_kp_kd_still_work_with_a_warning_and_the_same_run(paper_robot, paper_traj):
    with pytest.warns(DeprecationWarning, match=r"'kp' and 'kd' parameters of ComputedTorque"):
        old = rbfnn.ComputedTorque(kp=[90.0, 60.0], kd=[18.0, 15.0])
    assert old.params()["kp"] == [90.0, 60.0]
    got = _run(paper_robot, paper_traj, old)
    new = _run(paper_robot, paper_traj, rbfnn.ComputedTorque(K1=[5.0, 4.0], K2=[18.0, 15.0]))
    np.testing.assert_allclose(got.tau_fb, new.tau_fb, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(old.K1_, [5.0, 4.0])
    np.testing.assert_allclose(old.K2_, [18.0, 15.0])
    with pytest.warns(DeprecationWarning, match="'kd' parameter of ComputedTorque is deprecated"):
        half = rbfnn.ComputedTorque(kd=40.0)  # kp stays "auto"
    half.setup(paper_robot, paper_traj, DT)
    assert half.kp_.tolist() == [100.0, 100.0] and half.kd_.tolist() == [40.0, 40.0]
    with pytest.raises(rbfnn.ParameterError, match="deprecated form of 'K1' and 'K2'; give one"):
        rbfnn.ComputedTorque(K1=5.0, kd=20.0)
    with pytest.raises(rbfnn.ParameterError, match="'kp' parameter of ComputedTorque must be"):
        with pytest.warns(DeprecationWarning):
            rbfnn.ComputedTorque(kp=-1.0)


def test_ctc_by_position_reads_the_old_kp_kd_with_a_warning(paper_robot, paper_traj):
    with pytest.warns(DeprecationWarning) as record:
        old = rbfnn.ComputedTorque(100.0, 20.0)
    assert "Passing kp, kd to ComputedTorque by position" in str(record[0].message)
    assert "use 'K1' and 'K2' (K1 = kp / kd, K2 = kd)" in str(record[1].message)
    assert old.setup(paper_robot, paper_traj, DT).kp_.tolist() == [100.0, 100.0]
    assert rbfnn.ComputedTorque().setup(paper_robot, paper_traj, DT).kp_.tolist() == [100.0] * 2


@pytest.mark.parametrize(
    ("cls", "args", "kw"),
    [
        (rbfnn.PID, ("auto", "auto", 0.1), {"KI": 0.1}),
        (rbfnn.MBFF, ("auto", "auto", None, True), {"model": None, "average": True}),
    ],
)
def test_parameters_after_the_gains_by_position_warn(cls, args, kw, paper_robot, paper_traj):
    with pytest.warns(DeprecationWarning, match=f"to {cls.__name__} by position is deprecated"):
        old = cls(*args)
    assert old.params() == cls(**kw).params()
    with pytest.raises(TypeError, match="multiple values for argument"):
        cls(*args, **kw)
    with pytest.raises(TypeError, match="positional arguments"):
        cls(*args, 1, 2, 3, 4)


def test_every_controller_takes_only_its_gains_by_position():
    for name, factory in rbfnn.CONTROLLERS.items():
        cls = factory if inspect.isclass(factory) else factory.func
        params = list(inspect.signature(cls).parameters.values())
        positional = [p.name for p in params if p.kind is p.POSITIONAL_OR_KEYWORD]
        assert positional in (["K1", "K2"], []), (name, positional)
        assert positional == ["K1", "K2"] or cls is rbfnn.ComputedTorque, name


def test_rbfnn_weights0_and_weights_are_initial_weight_and_start_from(paper_robot, paper_traj):
    with pytest.warns(DeprecationWarning, match="'weights0' parameter of RBFNN .*'initial_weight'"):
        old = rbfnn.RBFNN(m=4, n_init=1, weights0=0.5)
    new = rbfnn.RBFNN(m=4, n_init=1, initial_weight=0.5)
    assert old.initial_weight == 0.5 and old.params() == new.params()
    np.testing.assert_array_equal(_run(paper_robot, paper_traj, old).q,
                                  _run(paper_robot, paper_traj, new).q)  # fmt: skip
    known = old.knowledge(rbfnn.simulate(paper_robot, old, paper_traj, 2.0, control_dt=DT))
    for cls in (rbfnn.RBFNN, rbfnn.FrozenRBFNN):
        with pytest.warns(DeprecationWarning, match=f"'weights' parameter of {cls.__name__}"):
            warm = cls(weights=known)
        assert warm.start_from is known and "start_from" in warm.params()
        a, b = (_run(paper_robot, paper_traj, c) for c in (warm, cls(start_from=known)))
        np.testing.assert_array_equal(a.tau_ff, b.tau_ff)
    with pytest.raises(rbfnn.ParameterError, match="'weights' parameter of RBFNN is the deprec"):
        rbfnn.RBFNN(weights=known, start_from=known)
    with pytest.raises(rbfnn.ParameterError, match="FrozenRBFNN needs the 'start_from' param"):
        rbfnn.FrozenRBFNN()


def test_the_registry_and_sweeps_take_the_old_names_and_list_the_new():
    from rbfnn.controllers import parameter_names
    from rbfnn.sweep import spec_from_dict

    names = parameter_names("rbfnn-o")
    assert "initial_weight" in names and "start_from" in names
    assert "weights0" not in names and "weights" not in names
    with pytest.warns(DeprecationWarning, match="'weights0' parameter of RBFNN"):
        rbfnn.make_controller("rbfnn-o", weights0=0.0)
    with pytest.raises(
        rbfnn.ParameterError, match=r"'foo'; its parameters are K1, .*start_from, guard\."
    ):
        rbfnn.make_controller("rbfnn-o", foo=1)
    with pytest.warns(DeprecationWarning, match="'weights0' parameter of RBFNN"):
        spec_from_dict(
            {"experiment": {"robot": "paper_2dof", "params": {"weights0": 0.0}}, "grid": {"m": [5]}}
        )


# --------------------------------------------------------------------------- saving
def test_result_save_full_still_works_with_a_warning(paper_robot, paper_traj, tmp_path):
    from rbfnn.result import saved_bytes

    res = rbfnn.simulate(paper_robot, "pd", paper_traj, 50.0, control_dt=DT)
    with pytest.warns(DeprecationWarning, match="'full' parameter of Result.save is deprecated"):
        full = rbfnn.Result.load(res.save(tmp_path / "full.npz", full=True))
    with pytest.warns(DeprecationWarning, match="compact=True writes the compact form"):
        small = rbfnn.Result.load(res.save(tmp_path / "small.npz", full=False))
    assert not full.compact and small.compact
    np.testing.assert_array_equal(full.q, res.q)
    lossless = rbfnn.Result.load(res.save(tmp_path / "default.npz"))
    np.testing.assert_array_equal(lossless.q, res.q)
    with pytest.raises(rbfnn.ParameterError, match="deprecated opposite of 'compact'"):
        res.save(tmp_path / "both.npz", compact=True, full=False)
    args = (len(res), DT, 2, 2)
    with pytest.warns(DeprecationWarning, match="'full' parameter of saved_bytes"):
        assert saved_bytes(*args, full=False) == saved_bytes(*args, compact=True)
    assert saved_bytes(*args) == saved_bytes(*args, compact=False) > saved_bytes(*args, compact=1)
