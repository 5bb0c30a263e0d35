"""A quality-diversity archive's figures: fitness per cell (the heatmap), slopes walked per cell (the
robustness map), and coverage and QD score over the iterations."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..analysis.archive import cell_grid
from . import new_figure


def _axis_label(archive: dict[str, np.ndarray], i: int) -> str:
    names = [str(n) for n in archive["names"]]
    return names[i] if i < len(names) else ""


def _panel(fig, ax, archive: dict[str, np.ndarray], values: np.ndarray, title: str, label: str, cmap: str,
           vmin: float | None = None, vmax: float | None = None) -> None:
    grid = cell_grid(archive, values)
    ranges = np.asarray(archive["ranges"], dtype=float)
    y_range = ranges[1] if len(ranges) > 1 else (0.0, 1.0)
    image = ax.imshow(grid.T, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest",
                      extent=(ranges[0][0], ranges[0][1], y_range[0], y_range[1]))
    ax.set_facecolor("#eeeeee")  # empty cells
    names = [str(n) for n in archive["names"]]
    third = f" (best over {names[2]})" if len(names) > 2 else ""
    ax.set(xlabel=_axis_label(archive, 0), ylabel=_axis_label(archive, 1), title=title + third)
    fig.colorbar(image, ax=ax, label=label)


def archive_figure(archive: dict[str, np.ndarray], slopes: Sequence[float] | None = None):
    """The heatmap (fitness per cell); with `slopes` (slopes walked per elite, archive order) beside it
    the robustness map."""
    fig = new_figure(11 if slopes is not None else 6, 4.5)
    axes = fig.subplots(1, 2 if slopes is not None else 1)
    axes = np.atleast_1d(axes)
    n = len(archive["fitness"])
    _panel(fig, axes[0], archive, np.asarray(archive["fitness"], dtype=float),
           f"fitness per cell ({n} elites)", "fitness (m)", "viridis")
    if slopes is not None:
        _panel(fig, axes[1], archive, np.asarray(slopes, dtype=float), "slopes of -5..+5° walked",
               "slopes walked", "magma", 0, 11)
    fig.tight_layout()
    return fig


def archive_history_figure(history: Sequence[dict[str, float]]):
    """Coverage and QD score over the iterations of a quality-diversity run."""
    fig = new_figure(10, 3.6)
    ax_cov, ax_qd = fig.subplots(1, 2)
    gen = [r["generation"] for r in history]
    ax_cov.plot(gen, [100 * r["coverage"] for r in history], color="black")
    ax_cov.set(xlabel="iteration", ylabel="coverage (% of cells)", title="(a) coverage")
    ax_qd.plot(gen, [r["qd_score"] for r in history], color="black")
    ax_qd.set(xlabel="iteration", ylabel="QD score (m)", title="(b) QD score")
    fig.tight_layout()
    return fig
