"""Figures, with matplotlib's non-interactive Agg backend, saved atomically as PNG.

- :mod:`.figure`: the backend, colours and :func:`save_figure`;
- :mod:`.paper`: the paper's Figs. 1 and 3-7;
- :mod:`.runs`: one run's tracking error, torques and weights;
- :mod:`.scaling`: ``rbfnn bench scaling``'s figures;
- :mod:`.sweeps`: a sweep's heatmap;
- :mod:`.timing`: the wall-clock loop's round trips.

Imported lazily: ``import rbfnn`` does not import matplotlib.
"""

from __future__ import annotations

from .figure import COLORS, pyplot, save_figure
from .paper import paper_figures, tracking_figure
from .runs import run_figures
from .scaling import scaling_figures
from .sweeps import sweep_heatmap
from .timing import timing_figure

__all__ = [
    "COLORS",
    "pyplot",
    "save_figure",
    "tracking_figure",
    "paper_figures",
    "run_figures",
    "scaling_figures",
    "sweep_heatmap",
    "timing_figure",
]
