"""The paper's evolution figure: (a) best and mean fitness, (b) percentage of fallen gaits."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import new_figure


def evolution_figure(runs: Sequence[tuple[str, Sequence[dict[str, float]]]]):
    """One line per run; with several runs also the mean and the min-max spread across them."""
    fig = new_figure(10, 4)
    ax_fit, ax_fall = fig.subplots(1, 2)
    many = len(runs) > 1
    for label, history in runs:
        gen = [r["generation"] for r in history]
        alpha = 0.35 if many else 1.0
        ax_fit.plot(gen, [r["best_so_far"] for r in history], color="black", alpha=alpha,
                    label=None if many else "best")
        ax_fit.plot(gen, [r["mean"] for r in history], color="grey", ls="--", alpha=alpha,
                    label=None if many else "mean")
        ax_fall.plot(gen, [100 * r["fraction_fallen"] for r in history], color="black", alpha=alpha,
                     label=label if many else None)
    if many:
        n = min(len(h) for _, h in runs)
        gen = np.arange(n)
        for key, ax, scale, style in (("best_so_far", ax_fit, 1, "-"), ("mean", ax_fit, 1, "--"),
                                      ("fraction_fallen", ax_fall, 100, "-")):
            values = np.array([[r[key] for r in h[:n]] for _, h in runs]) * scale
            ax.fill_between(gen, values.min(axis=0), values.max(axis=0), color="tab:blue", alpha=0.15)
            ax.plot(gen, values.mean(axis=0), color="tab:blue", ls=style, lw=2,
                    label=f"{key.replace('_so_far', '')} (mean of {len(runs)})")
    ax_fit.set(xlabel="generation", ylabel="fitness (m)", title="(a) best and mean fitness")
    ax_fall.set(xlabel="generation", ylabel="fallen (%)", title="(b) unstable gaits", ylim=(0, 105))
    ax_fit.legend(loc="lower right", fontsize=8)
    if many:
        ax_fall.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    return fig
