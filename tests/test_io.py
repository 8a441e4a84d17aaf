"""Nothing lost: writes are atomic under SIGKILL, and loading never unpickles."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rbfnn
from rbfnn.errors import ParameterError

WRITER = r"""
import sys, numpy as np
from rbfnn.io import write_json
from rbfnn.result import Result
path_json, path_npz = sys.argv[1], sys.argv[2]
n = 400_000
k = 0
while True:
    k += 1
    v = float(k % 2)
    write_json(path_json, {"version": k, "data": [v] * 200_000})
    a = np.full((n, 2), v)
    Result(t=np.arange(n) * 1e-3, q=a, v=a, q_des=a, v_des=a, a_des=a, e=a, tau_fb=a,
           tau_ff=a, meta={"version": k}).save(path_npz)
    print(k, flush=True)
"""


def test_sigkill_while_writing_leaves_the_old_file_or_the_new_one(tmp_path):
    pj, pn = tmp_path / "metrics.json", tmp_path / "run.npz"
    rng = np.random.default_rng(0)
    for _ in range(4):
        proc = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(pj), str(pn)], stdout=subprocess.PIPE, text=True
        )
        assert proc.stdout.readline()  # at least one complete pair exists
        time.sleep(rng.uniform(0.05, 0.6))  # then kill it somewhere inside a write
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        doc = json.loads(pj.read_text())
        assert set(doc["data"]) == {float(doc["version"] % 2)}
        res = rbfnn.Result.load(pn)
        v = float(res.meta["version"] % 2)
        assert np.all(res.q == v) and len(res) == 400_000
    leftovers = [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert all(p.name.endswith(".tmp") for p in leftovers)  # only temporaries can be left


def test_loading_never_unpickles(tmp_path):
    bad = tmp_path / "evil.npz"
    np.savez(bad, t=np.array([object()], dtype=object), header_json=np.zeros(1, np.uint8))
    with pytest.raises(ParameterError, match="not a readable rbfnn result"):
        rbfnn.Result.load(bad)


def test_prepare_output_dir_creates_and_checks(tmp_path):
    from rbfnn.io import prepare_output_dir

    out = prepare_output_dir(tmp_path / "a" / "b", "--out")
    assert out.is_dir() and list(out.iterdir()) == []  # the write probe is removed
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ParameterError, match=r"The '--out' option .* \(it is an existing file\)"):
        prepare_output_dir(f, "--out")
    with pytest.raises(ParameterError, match=r"The '--out' option .* is a file\)"):
        prepare_output_dir(f / "sub" / "dir", "--out")
    assert not (f.parent / "sub").exists()


def test_prepare_output_file_checks_its_folder(tmp_path):
    from rbfnn.io import prepare_output_file

    assert prepare_output_file(tmp_path / "new" / "x.json").parent.is_dir()
    with pytest.raises(ParameterError, match=r"The '--json' option .* existing folder"):
        prepare_output_file(tmp_path, "--json")
    f = tmp_path / "file"
    f.write_text("x")
    assert prepare_output_file(f) == f  # an existing file is replaced later, atomically
    with pytest.raises(ParameterError, match=r"The '--json' option .* is a file\)"):
        prepare_output_file(f / "x.json", "--json")
