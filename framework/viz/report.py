"""One self-contained HTML report: metrics table, figures, settings and the replay.

Everything is inside the one file (figures as data URIs, the Meshcat viewer and scene in an
``<iframe srcdoc>``), so it can be mailed, attached to a notebook or archived with a paper.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError

__all__ = ["write_report", "report_html", "default_figures"]

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".svg": "image/svg+xml"}


def _fmt(x: Any) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return html.escape(str(x))
    if not math.isfinite(v):
        return str(v)
    return f"{v:.3g}"


def default_metrics(results: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """MATE, MAAE and RMS of each run over its reference's last period (or the whole run)."""
    out = {}
    for name, r in results.items():
        period = r.meta.get("period")
        window = float(period) if period and float(period) < float(r.t[-1]) else None
        m = dict(r.metrics(window)) if len(r) else {}
        m["status"] = r.status
        m["window"] = f"last {window:g} s" if window else f"{float(r.t[0]):g}-{float(r.t[-1]):g} s"
        out[name] = m
    return out


#: Which of a joint's units (position, effort) each metric is in.
_METRIC_UNIT = {"MATE": 0, "RMS": 0, "MAAE": 1}


def _unit_labels(k: str, n: int, units: Sequence[tuple[str, str]] | None) -> tuple[str, list]:
    """The caption's unit (when all joints share it) and each column's (when they do not)."""
    if units is None or k not in _METRIC_UNIT or len(units) != n:
        return "", [""] * n
    cols = [u[_METRIC_UNIT[k]] for u in units]
    if len(set(cols)) == 1:
        return f" ({cols[0]})", [""] * n
    return "", [f" ({u})" for u in cols]


def metrics_tables(
    metrics: Mapping[str, Mapping[str, Any]], units: Sequence[tuple[str, str]] | None = None
) -> str:
    """One HTML table per index (MATE, MAAE, RMS, ...): a row per run, a column per joint.

    Parameters
    ----------
    metrics : dict of str to dict
        ``{run: {"MATE": [...], ...}}``, one entry a joint.
    units : list of (str, str), optional
        Each joint's (position, effort) unit (:meth:`rbfnn.Robot.units`): MATE and RMS are in
        the first, MAAE in the second (rad and N m, or m and N for a prismatic joint).
    """
    keys: list[str] = []
    for m in metrics.values():
        for k, v in m.items():
            if isinstance(v, (list, tuple, np.ndarray)) and k not in keys:
                keys.append(k)
    parts = []
    for k in keys:
        n = max(len(m.get(k, [])) for m in metrics.values())
        cap_unit, col_units = _unit_labels(k, n, units)
        head = "".join(
            f"<th>{html.escape(k)}<sub>{j + 1}</sub>{html.escape(col_units[j])}</th>"
            for j in range(n)
        )
        rows = []
        for name, m in metrics.items():
            vals = list(m.get(k, []))
            cells = "".join(f"<td>{_fmt(v)}</td>" for v in vals + [""] * (n - len(vals)))
            extra = m.get("status")
            flag = "" if extra in (None, "success") else f" ({html.escape(str(extra))})"
            rows.append(f"<tr><th>{html.escape(str(name))}{flag}</th>{cells}</tr>")
        parts.append(
            f'<table class="metrics"><caption>{html.escape(k + cap_unit)}</caption><tr><th>run</th>'
            f"{head}</tr>{''.join(rows)}</table>"
        )
    windows = {m.get("window") for m in metrics.values() if m.get("window")}
    note = (
        f"<p class='note'>Window: {html.escape(', '.join(sorted(windows)))}.</p>" if windows else ""
    )
    return "\n".join(parts) + note


def default_figures(
    results: Mapping[str, Any], units: Sequence[tuple[str, str]] | None = None
) -> list[tuple[str, bytes]]:
    """Tracking error and torque against time, one axis per joint, as PNG bytes.

    Drawn with :class:`matplotlib.figure.Figure` directly (no pyplot state).

    Parameters
    ----------
    results : dict of str to Result
    units : list of (str, str), optional
        Each joint's (position, effort) unit (:meth:`rbfnn.Robot.units`); default rad and N m.
    """
    from matplotlib.figure import Figure

    figs = []
    runs = list(results.items())
    nv = max(r.nv for _, r in runs)
    if units is None or len(units) != nv:
        units = [("rad", "N m")] * nv
    for title, attr, which in (
        ("Tracking error |e1|", "e", 0),
        ("Commanded torque", "tau", 1),
    ):
        shared = {u[which] for u in units}
        title = f"{title} ({shared.pop()})" if len(shared) == 1 else title
        fig = Figure(figsize=(8, 1.6 * nv + 0.8), dpi=90, layout="constrained")
        axes = fig.subplots(nv, 1, sharex=True, squeeze=False)[:, 0]
        for name, r in runs:
            y = np.asarray(getattr(r, attr))
            step = max(1, len(r.t) // 4000)  # a few thousand points per line is plenty
            for j in range(min(nv, y.shape[1])):
                vals = np.abs(y[::step, j]) if attr == "e" else y[::step, j]
                axes[j].plot(r.t[::step], vals, lw=0.8, label=name)
        for j, ax in enumerate(axes):
            ax.set_ylabel(f"joint {j + 1} ({units[j][which]})")
            if attr == "e":
                ax.set_yscale("log")
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel("t (s)")
        axes[0].set_title(title)
        if len(runs) > 1:
            axes[0].legend(fontsize=7, ncol=min(len(runs), 6))
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        figs.append((title, buf.getvalue()))
    return figs


def _figure_items(figures: Any) -> list[tuple[str, str, bytes]]:
    """(caption, mime, bytes) of each figure file or (caption, png bytes) pair."""
    if figures is None:
        return []
    if isinstance(figures, Mapping):
        items = list(figures.items())
    elif isinstance(figures, (str, os.PathLike)):
        items = [(Path(figures).stem, figures)]
    elif isinstance(figures, Sequence):
        items = [(f[0], f[1]) if isinstance(f, tuple) else (Path(f).stem, f) for f in figures]
    else:
        raise ParameterError(
            "The 'figures' parameter of write_report must be paths, a dict of caption to path, "
            f"or None. Got {type(figures).__name__} instead."
        )
    out = []
    for caption, src in items:
        if isinstance(src, bytes):
            out.append((str(caption), "image/png", src))
            continue
        p = Path(src)
        mime = _MIME.get(p.suffix.lower())
        if mime is None:
            raise ParameterError(
                f"{p}: a report figure must be a .png, .jpg or .svg file. Got {p.suffix!r}."
            )
        try:
            out.append((str(caption), mime, p.read_bytes()))
        except OSError as exc:
            raise ParameterError(f"{p}: cannot read the figure ({exc.strerror}).") from None
    return out


def report_html(
    results: Any,
    robot: Any = None,
    *,
    metrics: Mapping[str, Mapping[str, Any]] | None = None,
    figures: Any = None,
    settings: Any = None,
    title: str | None = None,
    replay: bool | Mapping[str, Any] = True,
    default_plots: bool | None = None,
    prebuilt: tuple | None = None,
) -> str:
    """The report as one HTML string (see :func:`write_report`)."""
    from .api import replay_page
    from .replay import as_results, resolve_robot

    runs = as_results(results)
    rob = resolve_robot(robot, runs)
    metrics = dict(metrics) if metrics is not None else default_metrics(runs)
    units = rob.units()
    items = _figure_items(figures)
    if default_plots or (default_plots is None and not items):
        items += [(cap, "image/png", png) for cap, png in default_figures(runs, units)]
    if settings is None:
        settings = {name: r.meta for name, r in runs.items()}
    title = title or f"rbfnn report: {', '.join(runs)} on {rob.name}"

    sections = [f"<h1>{html.escape(title)}</h1>"]
    status = {n: r.status for n, r in runs.items() if r.status != "success"}
    if status:
        msgs = "; ".join(f"{n}: {runs[n].message or s}" for n, s in status.items())
        sections.append(f"<p class='warn'>Runs that did not finish: {html.escape(msgs)}</p>")
    sections.append("<h2>Metrics</h2>" + metrics_tables(metrics, units))
    if replay:
        if prebuilt is not None:
            page, info = prebuilt[0], prebuilt[1]
        else:
            kw = dict(replay) if isinstance(replay, Mapping) else {}
            page, info, _ = replay_page(runs, rob, **kw)
        note = f" ({html.escape(info.note)})" if info.note else ""
        sections.append(
            "<h2>Replay</h2>"
            f"<p class='note'>{html.escape(', '.join(info.names))}, {info.t0:g}-{info.t1:g} s"
            f"{note}. Green ghost: desired configuration; red line: tool trail. Open "
            "<i>Controls &rarr; Animations</i> to play, pause or scrub; drag to turn the view.</p>"
            f'<iframe class="replay" title="replay" srcdoc="{html.escape(page, quote=True)}">'
            "</iframe>"
        )
    if items:
        figs = "".join(
            f"<figure><img alt='{html.escape(cap)}' src='data:{mime};base64,"
            f"{base64.b64encode(data).decode('ascii')}'><figcaption>{html.escape(cap)}"
            "</figcaption></figure>"
            for cap, mime, data in items
        )
        sections.append("<h2>Figures</h2>" + figs)
    text = json.dumps(settings, indent=2, default=_jsonable, allow_nan=True)
    sections.append(f"<h2>Settings</h2><pre class='settings'>{html.escape(text)}</pre>")
    return _REPORT.format(title=html.escape(title), body="\n".join(sections))


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return repr(x)


def write_report(
    path: str | os.PathLike,
    results: Any,
    robot: Any = None,
    *,
    metrics: Mapping[str, Mapping[str, Any]] | None = None,
    figures: Any = None,
    settings: Any = None,
    title: str | None = None,
    replay: bool | Mapping[str, Any] = True,
    default_plots: bool | None = None,
    prebuilt: tuple | None = None,
) -> Path:
    """Write one self-contained HTML report of some runs.

    Parameters
    ----------
    path : str or os.PathLike
        Destination, written atomically.
    results : Result, dict of str to Result, or list of Result
    robot : Robot, str or path, optional
        For the replay; default rebuilt from the results' metadata.
    metrics : dict, optional
        ``{run: {"MATE": [...], "MAAE": [...], ...}}`` (rad and N m; m and N for prismatic
        joints); default each run's metrics over its reference's last period.
    figures : paths, dict of caption to path, or list of (caption, PNG bytes), optional
        Embedded as data URIs.
    settings : JSON-able, optional
        Shown verbatim; default each run's ``meta``.
    title : str, optional
    replay : bool or dict
        Include the replay; a dict passes options (``window``, ``speed``, ...) to it.
    default_plots : bool, optional
        Add tracking-error and torque plots; default only when no figures are given.
    prebuilt : tuple, optional
        What :func:`rbfnn.viz.api.replay_page` returned for these results and ``replay``
        options, embedded as it is instead of building the replay again.

    Returns
    -------
    pathlib.Path
    """
    from ..io import write_text

    page = report_html(
        results,
        robot,
        metrics=metrics,
        figures=figures,
        settings=settings,
        title=title,
        replay=replay,
        default_plots=default_plots,
        prebuilt=prebuilt,
    )
    return write_text(path, page)


_REPORT = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ font: 14px/1.4 sans-serif; margin: 1.5em auto; max-width: 1100px; padding: 0 1em;
    color: #222; }}
  h1 {{ font-size: 1.5em; }}
  table.metrics {{ border-collapse: collapse; margin: 0.5em 1.5em 1em 0; display: inline-table;
    vertical-align: top; }}
  table.metrics caption {{ font-weight: bold; text-align: left; }}
  table.metrics th, table.metrics td {{ border: 1px solid #ccc; padding: 2px 8px;
    text-align: right; font-variant-numeric: tabular-nums; }}
  table.metrics th:first-child {{ text-align: left; }}
  iframe.replay {{ width: 100%; height: 560px; border: 1px solid #ccc; }}
  figure {{ margin: 1em 0; }}
  figure img {{ max-width: 100%; }}
  figcaption, .note {{ color: #555; font-size: 0.9em; }}
  .warn {{ color: #a00; }}
  pre.settings {{ background: #f6f6f6; padding: 0.8em; overflow: auto; max-height: 40em;
    font-size: 12px; }}
</style>
</head>
<body>
{body}
</body>
</html>
"""
