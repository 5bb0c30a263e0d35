"""The network figure: (a) the eight neurons laid out as the body, (b) the connectivity matrix."""

from __future__ import annotations

import numpy as np

from ..config import NEURONS, Config
from ..cpg.genome import Network, weight_matrix
from . import new_figure

# hips above knees; the right leg on the right
POSITIONS = {"RH-F": (2.0, 2.0), "RH-E": (3.0, 2.0), "LH-F": (0.0, 2.0), "LH-E": (-1.0, 2.0),
             "RK-F": (2.0, 0.0), "RK-E": (3.0, 0.0), "LK-F": (0.0, 0.0), "LK-E": (-1.0, 0.0)}


def network_figure(net: Network, cfg: Config):
    """Returns (figure, W). Arrows: blue inhibitory, red excitatory, width by |weight|."""
    W = weight_matrix(net, cfg)
    fig = new_figure(12, 5)
    ax_net, ax_mat = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.2, 1]})
    biggest = max(float(np.abs(W).max()), 1e-12)
    for (to, frm) in zip(*np.nonzero(W), strict=True):
        w = W[to, frm]
        x0, y0 = POSITIONS[NEURONS[frm]]
        x1, y1 = POSITIONS[NEURONS[to]]
        ax_net.annotate("", xy=(x1, y1), xytext=(x0, y0),
                        arrowprops=dict(arrowstyle="-|>", color="tab:blue" if w < 0 else "tab:red",
                                        lw=0.5 + 3.0 * abs(w) / biggest, shrinkA=14, shrinkB=14,
                                        connectionstyle="arc3,rad=0.18"))
    for name, (x, y) in POSITIONS.items():
        ax_net.add_patch(_circle(x, y))
        ax_net.text(x, y, name, ha="center", va="center", fontsize=8)
    feedback = [("a1", net.a1, 2.0), ("a2", net.a2, 0.0)]
    for label, value, y in feedback:
        on = value != 0
        ax_net.annotate(f"feedback {label} = {value:.3f}" if on else f"feedback {label} off",
                        xy=(1.0, y - 0.35), ha="center", fontsize=8, color="darkgreen" if on else "0.6",
                        bbox=dict(boxstyle="round", fc="white", ec="darkgreen" if on else "0.8",
                                  ls="-" if on else ":"))
    ax_net.set(xlim=(-1.8, 3.8), ylim=(-0.9, 2.8), title="(a) network (blue −, red +)")
    ax_net.set_aspect("equal")
    ax_net.axis("off")
    limit = biggest
    ax_mat.imshow(W, cmap="coolwarm", vmin=-limit, vmax=limit)
    for i in range(8):
        for j in range(8):
            if W[i, j] != 0:
                ax_mat.text(j, i, f"{W[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax_mat.set_xticks(range(8), NEURONS, rotation=90, fontsize=8)
    ax_mat.set_yticks(range(8), NEURONS, fontsize=8)
    ax_mat.set(title="(b) connectivity W (row ← column)")
    fig.tight_layout()
    return fig, W


def _circle(x: float, y: float):
    from matplotlib.patches import Circle
    return Circle((x, y), 0.38, fc="white", ec="black")
