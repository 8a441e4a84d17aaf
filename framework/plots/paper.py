"""The paper's figures (Figs. 1 and 3-7) for a :class:`~rbfnn.paper.PaperRun`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .figure import COLORS, pyplot, save_figure, span

if TYPE_CHECKING:
    from ..paper import PaperRun
    from ..result import Result

__all__ = ["tracking_figure", "paper_figures"]


def tracking_figure(
    results: dict[str, Result], joint: int, windows: Sequence[tuple[float, float]], title: str
):
    """Desired vs measured position (top) and tracking error (bottom) of one joint."""
    plt = pyplot()
    fig, axes = plt.subplots(
        2, len(windows), figsize=(6.0 * len(windows), 6.2), squeeze=False, sharex="col"
    )
    for c, (t0, t1) in enumerate(windows):
        ax_q, ax_e = axes[0, c], axes[1, c]
        first = next(iter(results.values()))
        m = span(first, t0, t1)
        ax_q.plot(first.t[m], first.q_des[m, joint], "k--", lw=1.2, label="desired")
        for name, res in results.items():
            m = span(res, t0, t1)
            ax_q.plot(res.t[m], res.q[m, joint], color=COLORS.get(name), lw=1.0, label=name)
            ax_e.plot(res.t[m], res.e[m, joint], color=COLORS.get(name), lw=1.0, label=name)
        ax_e.set_yscale("symlog", linthresh=1e-6)
        ax_q.set_title(f"{title}, {t0:g}-{t1:g} s")
        ax_q.set_ylabel(f"q{joint + 1} (rad)")
        ax_e.set_ylabel(f"e{joint + 1} = q_d - q (rad)")
        ax_e.set_xlabel("t (s)")
        for ax in (ax_q, ax_e):
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=3, loc="upper right")
    fig.tight_layout()
    return fig


def _windows(results: dict[str, Result]) -> list[tuple[float, float]]:
    end = (
        max(float(r.t[-1]) for r in results.values())
        + next(iter(results.values())).meta["control_dt"]
    )
    first = (0.0, min(20.0, end))
    return [first] if end <= 40.0 else [first, (end - 20.0, end)]


def paper_figures(run: PaperRun, out: Path) -> list[Path]:
    """The paper's Figs. 1 and 3-7 for a :class:`~rbfnn.paper.PaperRun`, as PNGs in ``out``."""
    from ..paper import PAPER_ROWS, paper_setup

    plt = pyplot()
    out = Path(out)
    paths: list[Path] = []
    four = {k: v for k, v in run.results.items() if k in PAPER_ROWS and len(v)}
    win = _windows(four)
    robot, traj = paper_setup()

    # Fig. 1: hidden nodes along the joint-1 trajectory.
    fig = plt.figure(figsize=(6.4, 5.4))
    ax = fig.add_subplot(projection="3d")
    tt = np.linspace(0, traj.period, 400)
    z = traj.zd(tt)
    ax.plot(z[:, 0], z[:, 2], z[:, 4], "k-", lw=1.0, label="desired $Z_d$ (joint 1)")
    c = run.centers
    ax.scatter(
        c[:, 0],
        c[:, 2],
        c[:, 4],
        c="tab:blue",
        s=30,
        depthshade=False,
        label=f"{len(c)} K-means nodes",
    )
    ax.set_xlabel("$q_{d1}$ (rad)")
    ax.set_ylabel(r"$\dot q_{d1}$ (rad/s)")
    ax.set_zlabel(r"$\ddot q_{d1}$ (rad/s$^2$)")
    ax.set_title("Fig. 1: hidden nodes along the joint-1 trajectory")
    ax.legend(fontsize=8, loc="upper left")
    paths.append(save_figure(fig, out / "fig1_nodes.png"))

    # Figs. 3-4: tracking of links 1 and 2.
    for j, num in ((0, 3), (1, 4)):
        fig = tracking_figure(four, j, win, f"Fig. {num}: link {j + 1}")
        paths.append(save_figure(fig, out / f"fig{num}_tracking_link{j + 1}.png"))

    # Fig. 5: control outputs.
    fig, axes = plt.subplots(2, len(win), figsize=(6.0 * len(win), 6.0), squeeze=False)
    for col, (t0, t1) in enumerate(win):
        for j in range(2):
            ax = axes[j, col]
            for name, res in four.items():
                m = span(res, t0, t1)
                ax.plot(res.t[m], res.tau[m, j], color=COLORS.get(name), lw=1.0, label=name)
            ax.set_ylabel(f"tau{j + 1} (N m)")
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"Fig. 5: control outputs, {t0:g}-{t1:g} s")
        axes[1, col].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8, ncol=2)
    fig.tight_layout()
    paths.append(save_figure(fig, out / "fig5_control.png"))

    # Fig. 6: RBFNN-O output against the model feedforward, and K2 e2.
    if "RBFNN-O" in run.results and len(run.results["RBFNN-O"]):
        res = run.results["RBFNN-O"]
        t0, t1 = win[-1]
        m = span(res, t0, t1)
        model_ff = robot.rnea_batch(res.q_des[m], res.v_des[m], res.a_des[m])
        fig, axes = plt.subplots(2, 2, figsize=(12.0, 6.0), sharex=True)
        for j in range(2):
            ax = axes[0, j]
            ax.plot(
                res.t[m], res.tau_ff[m, j], color="tab:blue", lw=1.2, label=r"$\hat W^T S(Z_d)$"
            )
            ax.plot(
                res.t[m], model_ff[:, j], "k--", lw=1.0, label=r"$M(q_d)\ddot q_d + C\dot q_d + G$"
            )
            ax.set_title(f"Fig. 6: approximation, joint {j + 1}")
            ax.set_ylabel("N m")
            ax.legend(fontsize=8)
            ax = axes[1, j]
            ax.plot(res.t[m], res.tau_fb[m, j], color="tab:blue", lw=1.0, label=r"$K_2 e_2$")
            ax.plot(
                res.t[m],
                res.tau_ff[m, j] - model_ff[:, j],
                color="tab:gray",
                lw=1.0,
                label=r"$\hat W^T S - $ model feedforward",
            )
            ax.set_xlabel("t (s)")
            ax.set_ylabel("N m")
            ax.legend(fontsize=8)
            for a in axes[:, j]:
                a.grid(alpha=0.3)
        fig.tight_layout()
        paths.append(save_figure(fig, out / "fig6_approximation.png"))

    # Fig. 7: weight trajectories of RBFNN-O.
    if "RBFNN-O" in run.results and "weights" in run.results["RBFNN-O"].extras:
        ex = run.results["RBFNN-O"].extras
        fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.2))
        for j in range(2):
            axes[j].plot(ex["t_state"], ex["weights"][:, :, j], lw=0.9)
            axes[j].set_title(f"Fig. 7: RBFNN-O weights of link {j + 1}")
            axes[j].set_xlabel("t (s)")
            axes[j].set_ylabel(rf"$\hat W_{{{j + 1}}}$")
            axes[j].grid(alpha=0.3)
        fig.tight_layout()
        paths.append(save_figure(fig, out / "fig7_weights.png"))
    return paths
