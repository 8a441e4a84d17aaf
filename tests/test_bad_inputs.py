"""Every bad input of the corpus gets its documented outcome; the docs table is current."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from bad_inputs import CASES, REPO, run_case, table


@pytest.fixture(autouse=True)
def _at_repo(monkeypatch):
    monkeypatch.chdir(REPO)  # messages name corpus files by their relative path


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_documented_outcome(case):
    kind, msg = run_case(case)
    assert kind == case.outcome, (kind, msg)
    assert re.search(case.match, msg), msg
    assert "Traceback" not in msg


def test_at_least_fifteen_bad_urdfs():
    assert sum(c.name.endswith(".urdf") for c in CASES) >= 15


def test_docs_table_is_generated_from_the_corpus():
    assert (REPO / "docs" / "bad_inputs.md").read_text() == table()


def test_external_entities_are_never_read(tmp_path):
    """The entity points at a FIFO: opening it would block, so the load must not touch it."""
    fifo = tmp_path / "secret.fifo"
    os.mkfifo(fifo)
    urdf = tmp_path / "tree" / "arm.urdf"
    urdf.parent.mkdir()
    urdf.write_text(
        f'<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY s SYSTEM "{fifo.as_uri()}">]>'
        '<robot name="x"><link name="base"/><link name="a">&s;</link></robot>'
    )
    code = (
        "import rbfnn, sys\n"
        "try:\n    rbfnn.Robot.from_urdf(sys.argv[1])\n"
        "except rbfnn.URDFError as e:\n    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(urdf)], capture_output=True, text=True, timeout=60
    )
    assert "entities are never expanded" in out.stdout, out.stdout + out.stderr


def test_cli_prints_one_line_and_exits_2(tmp_path):
    bad = str(REPO / "tests" / "urdf_corpus" / "floating_root.urdf")

    def cli(*pre):
        return subprocess.run(
            [
                sys.executable,
                "-m",
                "rbfnn.cli",
                *pre,
                "run",
                "--robot",
                bad,
                "--duration",
                "1",
                "--out",
                str(tmp_path),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )

    res = cli()
    assert res.returncode == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rbfnn: error:") and "fixed-base" in err[0]
    assert "Traceback" in cli("--debug").stderr
