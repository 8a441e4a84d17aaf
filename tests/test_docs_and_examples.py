"""The README's Python example and the scripts of examples/ run as written."""

from __future__ import annotations

import re
import runpy
import sys

import pytest
from conftest import REPO


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert "MATE" in out and (tmp_path / "run.npz").is_file()


def test_the_api_page_example_runs(tmp_path, monkeypatch, capsys):
    text = (REPO / "docs" / "api.md").read_text()
    (block,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    monkeypatch.chdir(tmp_path)
    exec(compile(block, "docs/api.md", "exec"), {"__name__": "__api__"})
    assert "MATE" in capsys.readouterr().out and (tmp_path / "run.npz").is_file()


def test_the_docs_link_only_pages_that_exist():
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#:]+\.(?:md|png))\)", page.read_text()):
            assert (page.parent / target).is_file(), f"{page.name} links {target}, which is missing"


@pytest.mark.parametrize("script", ["paper_experiment.py", "own_urdf.py"])
def test_examples_run_on_a_short_horizon(script, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [script, "--duration", "2"])
    runpy.run_path(str(REPO / "examples" / script), run_name="__main__")
    assert "MATE" in capsys.readouterr().out
