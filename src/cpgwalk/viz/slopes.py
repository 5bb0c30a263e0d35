"""Distance and falls against ground slope."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from . import new_figure


def slopes_figure(rows: Sequence[dict[str, Any]]):
    fig = new_figure(6, 3.5)
    ax = fig.add_subplot(1, 1, 1)
    x = [r["slope"] for r in rows]
    ax.plot(x, [r["distance"] for r in rows], "-", color="black")
    walked = [r for r in rows if not r["fell"]]
    fell = [r for r in rows if r["fell"]]
    ax.plot([r["slope"] for r in walked], [r["distance"] for r in walked], "o", color="black", label="no fall")
    ax.plot([r["slope"] for r in fell], [r["distance"] for r in fell], "x", color="tab:red", ms=8, label="fell")
    ax.set(xlabel="slope (deg, + uphill)", ylabel="distance (m)", title="distance against ground slope")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def slopes_table(rows: Sequence[dict[str, Any]]) -> str:
    lines = ["slope (deg)  distance (m)  fell  t_fall (s)"]
    for r in rows:
        t_fall = f"{r['t_fall']:.3f}" if r["fell"] else "—"
        lines.append(f"{r['slope']:11.2f}  {r['distance']:12.4f}  {'yes' if r['fell'] else 'no ':4}  {t_fall:>10}")
    return "\n".join(lines)
