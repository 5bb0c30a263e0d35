"""The gait-analysis figure: the return map, the Floquet multipliers against the unit circle, and
the robustness chart (slopes walked, pushes, rough terrain)."""

from __future__ import annotations

import numpy as np

from ..analysis.gait import GaitAnalysis
from . import new_figure


def analysis_figure(g: GaitAnalysis):
    """(a) theta1 and hip height at right touchdown k+1 against k; (b) the multipliers in the complex
    plane with the unit circle; (c) hip progress on each slope, walked or not, with the pushes and
    the rough-terrain amplitude survived."""
    fig = new_figure(12, 3.8)
    ax = fig.add_subplot(1, 3, 1)
    s = np.asarray(g.section, dtype=float).reshape(-1, 6)
    if s.shape[0] >= 2:
        ax.plot(s[:-1, 1], s[1:, 1], "o-", color="black", ms=4, label="θ1 (rad)")
        ax.plot(s[:-1, 0], s[1:, 0], "s-", color="tab:blue", ms=4, label="hip height (m)")
        lo, hi = float(min(s[:, :2].min(), 0)), float(s[:, :2].max())
        ax.plot([lo, hi], [lo, hi], ":", color="grey", lw=1)
        ax.legend(fontsize=8)
    ax.set(xlabel="at right touchdown k", ylabel="at right touchdown k + 1",
           title=f"(a) return map (period {g.period or 'none'})")
    ax = fig.add_subplot(1, 3, 2)
    circle = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(circle), np.sin(circle), "-", color="grey", lw=1)
    if g.multipliers:
        m = np.asarray(g.multipliers, dtype=float)
        ax.plot(m[:, 0], m[:, 1], "x", color="tab:red", ms=7)
        reach = max(1.2, float(np.abs(m).max()) * 1.1)
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach))
    ax.set_aspect("equal")
    stable = "unknown" if g.stable is None else ("yes" if g.stable else "no")
    ax.set(xlabel="Re", ylabel="Im", title=f"(b) Floquet multipliers (stable: {stable})")
    ax = fig.add_subplot(1, 3, 3)
    if g.slopes:
        x = [row["slope"] for row in g.slopes]
        d = [row["distance"] for row in g.slopes]
        colors = ["black" if row["walked"] else "tab:red" for row in g.slopes]
        ax.bar(x, d, color=colors, width=0.7)
        ax.axhline(0.5, color="grey", ls=":", lw=1)
    push = "—" if g.push_forward is None else f"{g.push_forward:.3f} / {g.push_backward:.3f} N s"
    rough = "—" if g.roughness is None else f"{g.roughness * 1000:.1f} mm"
    ax.set(xlabel="slope (deg; black: walked)", ylabel="hip progress (m)",
           title=f"(c) {g.slopes_walked} of {len(g.slopes)} slopes; pushes {push}; rough {rough}")
    ax.title.set_fontsize(9)
    fig.tight_layout()
    return fig
