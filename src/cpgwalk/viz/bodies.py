"""The evolved bodies side by side (genome.body, docs/howto/morphology.md)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from . import new_figure


def bodies_figure(bodies: Sequence[tuple[str, Mapping[str, float]]], reference: Mapping[str, float]):
    """Each body standing straight, drawn to scale: the thigh (length l1) and shank (l2) as lines of width
    proportional to their masses, Link 1 as a disc of area proportional to m; `reference` (e.g. the
    paper's body) first, in grey. bodies: (label, {m, m1, l1, m2, l2, ...}) pairs."""
    rows = [("paper", reference)] + list(bodies)
    fig = new_figure(max(4.0, 0.55 * len(rows) + 1.0), 3.2)
    ax = fig.add_subplot(1, 1, 1)
    for i, (label, b) in enumerate(rows):
        colour = "0.55" if i == 0 else "tab:blue"
        x = 0.06 * i
        hip, knee = b["l1"] + b["l2"], b["l2"]
        ax.plot([x, x], [hip, knee], color=colour, lw=b["m1"] * 400, solid_capstyle="butt")
        ax.plot([x, x], [knee, 0.0], color=colour, lw=b["m2"] * 120, solid_capstyle="butt")
        ax.scatter([x], [hip], s=b["m"] * 1500, color=colour, zorder=3)
        ax.text(x, -0.012, label, ha="center", va="top", fontsize=6, rotation=90)
    ax.axhline(0.0, color="0.3", lw=0.5)
    ax.set_xlim(-0.04, 0.06 * (len(rows) - 1) + 0.04)
    ax.set_ylim(-0.06, 0.3)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_ylabel("height (m)")
    ax.set_title("evolved bodies standing: line widths ∝ link masses, disc area ∝ Link 1's mass", fontsize=8)
    fig.tight_layout()
    return fig
