"""``rbfnn paper`` end to end on a short horizon, and the CLI's error handling."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rbfnn.cli import main
from rbfnn.paper import PAPER_ROWS, PUBLISHED, format_table, paper_controller


def test_paper_command_writes_results_and_figures(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["paper", "--duration", "20", "--out", str(out), "--quiet", "--jobs", "1"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert set(PAPER_ROWS) <= set(doc["controllers"])
    for row in PAPER_ROWS:
        m = doc["controllers"][row]
        assert len(m["MATE"]) == len(m["MAAE"]) == 2
        assert all(np.isfinite(m["MATE"]))
    assert doc["not_in_paper"] == ["CTC", "MBFF-avg", "Slotine-Li", "ILC"]
    for fig in (
        "fig1_nodes.png",
        "fig3_tracking_link1.png",
        "fig4_tracking_link2.png",
        "fig5_control.png",
        "fig6_approximation.png",
        "fig7_weights.png",
    ):
        assert (out / fig).stat().st_size > 10_000
    assert (out / "runs" / "RBFNN-O.npz").is_file()
    text = capsys.readouterr().out
    assert "| RBFNN-O |" in text and "0.000937" in text  # the published value beside ours


def test_table_format():
    text = format_table({"published": PUBLISHED}, PAPER_ROWS)
    assert text.splitlines()[2].startswith("| PID | 1.32 | 0.0432 | 0.374 | 0.0327 |")


def test_paper_controllers_carry_the_papers_settings():
    c = paper_controller("RBFNN-L")
    assert (c.gamma, c.sigma, c.w0) == (6.0, 1.1, 10.0)
    np.testing.assert_array_equal(c.K1, [10.0, 6.0])
    assert paper_controller("PID").KI == 0.05


def test_cli_errors_are_one_line_with_exit_code_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["paper", "--duration", "-3"])
    assert info.value.code == 2
    assert "expected a positive" in capsys.readouterr().err


def test_a_run_shorter_than_the_table_window_is_indexed_whole_with_a_warning():
    from rbfnn.paper import run_paper, table_window

    assert table_window(200.0) == (190.0, 200.0)
    with pytest.warns(UserWarning, match=r"\(5 s\) is shorter than Table I's 10 s window"):
        run = run_paper(duration=5.0, rows=("PID",), centers=np.zeros((20, 6)), progress=False)
    assert run.settings["window"] == [0.0, 5.0]
    assert run.metrics["PID"]["MATE"] == run.results["PID"].metrics((0.0, 5.0))["MATE"]


def test_a_row_that_diverges_leaves_the_others_and_says_so(tmp_path, capsys, monkeypatch):
    import rbfnn.paper as paper

    def unstable_ctc(name, centers=None):
        if name == "CTC":
            return paper.make_controller("pd", K1=[1e4, 1e4], K2=[1e4, 1e4])
        return paper_controller(name, centers)

    monkeypatch.setattr(paper, "paper_controller", unstable_ctc)
    out = tmp_path / "paper"
    assert main(["paper", "--duration", "15", "--out", str(out), "--quiet", "--no-figures"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["controllers"]["CTC"] == {"status": "diverged"}
    assert all(np.isfinite(doc["controllers"][r]["MATE"]).all() for r in PAPER_ROWS)
    assert "| CTC (not in paper) | - |" in capsys.readouterr().out
