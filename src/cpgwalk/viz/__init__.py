"""Figures, animations and reports (optional extra: ``pip install -e ".[viz]"``).

Only the object-oriented Matplotlib API is used (``Figure`` + Agg canvas): nothing here
changes global plotting state, and the core never imports this package.
"""

from __future__ import annotations

from pathlib import Path

from ..extras import require


def require_matplotlib() -> None:
    """Raise a one-line error when the viz extra is not installed."""
    require("matplotlib", "this command")


def new_figure(width: float, height: float):
    """A Matplotlib Figure with an Agg canvas (inches)."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, stem: str | Path, formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """Save `fig` as STEM.png, STEM.pdf ...; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        fig.savefig(path, dpi=150 if fmt == "png" else None, bbox_inches="tight")
        paths.append(path)
    return paths
