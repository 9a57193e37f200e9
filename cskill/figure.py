"""Figures without pyplot's global state: importing cskill never picks a matplotlib backend for its user.

``subplots`` is ``matplotlib.pyplot.subplots`` on a free-standing :class:`matplotlib.figure.Figure` (no backend,
no figure manager; ``savefig`` renders it with Agg), so a user's interactive session keeps its own backend.
"""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure


def subplots(*args: Any, figsize=None, dpi=None, layout=None, **kw: Any):
    """(figure, axes) as ``pyplot.subplots`` gives them (``layout`` is the figure's, e.g. "constrained"), on a
    figure outside pyplot."""
    fig = Figure(figsize=figsize, dpi=dpi, layout=layout)
    return fig, fig.subplots(*args, **kw)
