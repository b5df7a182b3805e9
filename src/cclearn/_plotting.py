"""Matplotlib helpers shared by every figure of cclearn (the experiments and the recordings).

Each figure function sits beside the code whose results it draws (e.g.
:func:`cclearn.experiments.rank.plot_rank_traces`); what they share is here. A figure is a
:class:`matplotlib.figure.Figure` made by :func:`new_figure`, not a pyplot figure, so no GUI
backend or global state is involved whatever ``MPLBACKEND`` says, and matplotlib is imported
only when a figure is drawn: importing a module that can draw one does not import it.
:func:`save_figure` writes atomically (a temporary file in the same folder, then renamed
over the path), so a failed write leaves an existing file as it was.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ._atomic import atomic_output

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["new_figure", "save_figure"]


def new_figure(figsize: tuple[float, float]) -> Figure:
    """An empty figure of ``figsize`` inches with the constrained layout every figure uses."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def save_figure(figure: Figure, path: str | os.PathLike, *, dpi: int = 120) -> None:
    """Save ``figure`` to ``path`` atomically; the format follows the suffix (e.g. ``.png``)."""
    file_format = Path(path).suffix.lstrip(".").lower() or "png"
    with atomic_output(path, "wb") as stream:
        figure.savefig(stream, format=file_format, dpi=dpi)
