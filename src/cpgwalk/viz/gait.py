"""The paper's best-gait figure (stick figures) and the time series of one simulation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..evaluation.pack import ground_profile
from . import new_figure

LINK1_LENGTH = 0.07  # m, the drawn orientation line of Link 1 (as the original draws it)
RIGHT = dict(color="black", ls="-", lw=1.2)
LEFT = dict(color="0.55", ls="--", lw=1.2)


@dataclass(frozen=True)
class GaitDrawing:
    """What `gait_figure` drew, for checks: row indices of the stick figures and of the
    contact marks of each foot."""

    stick_rows: np.ndarray
    right_marks: np.ndarray
    left_marks: np.ndarray


def stick_rows(t: np.ndarray, interval: float) -> np.ndarray:
    """Recorded rows nearest to t = 0, interval, 2 interval, ... (floor(t_end / interval) figures)."""
    count = int(np.floor(t[-1] / interval + 1e-9))
    times = np.arange(count) * interval
    return np.clip(np.searchsorted(t, times - 1e-12), 0, len(t) - 1)


def gait_figure(rollout, cfg: Config, interval: float = 0.055):
    """Stick figures every `interval` s (right leg solid black, left dashed grey), the centre of
    mass as dots, Link 1's orientation, the ground and the foot contacts below it."""
    d = rollout.data
    rows = stick_rows(d["t"], interval)
    x_min = min(d["foot_left_x"].min(), d["foot_right_x"].min(), d["hip_x"].min()) - 0.05
    x_max = max(d["foot_left_x"].max(), d["foot_right_x"].max(), d["hip_x"].max()) + 0.05
    width = float(np.clip(3 + 6 * (x_max - x_min), 6, 30))
    fig = new_figure(width, 3.2)
    ax = fig.add_subplot(1, 1, 1)
    for i in rows:
        for side, style in (("left", LEFT), ("right", RIGHT)):
            ax.plot([d["hip_x"][i], d[f"knee_{side}_x"][i], d[f"foot_{side}_x"][i]],
                    [d["hip_y"][i], d[f"knee_{side}_y"][i], d[f"foot_{side}_y"][i]], **style)
        th = d["theta1"][i]
        ax.plot([d["hip_x"][i], d["hip_x"][i] - LINK1_LENGTH * np.sin(th)],
                [d["hip_y"][i], d["hip_y"][i] + LINK1_LENGTH * np.cos(th)], color="0.6", lw=0.8)
    ax.plot(d["com_x"][rows], d["com_y"][rows], ".", color="black", ms=2)
    xs = np.linspace(x_min, x_max, 400)
    ground = ground_profile(cfg, xs)
    ax.plot(xs, ground, color="saddlebrown", lw=1)
    marks = {}
    for side, color, offset in (("left", "0.55", 0.012), ("right", "black", 0.024)):
        idx = rollout.contact_onsets(side)
        marks[side] = idx
        x = d[f"foot_{side}_x"][idx]
        ax.plot(x, ground_profile(cfg, x) - offset, "|", color=color, ms=5)
    ax.set_aspect("equal")
    ax.set(xlabel="x (m)", ylabel="y (m)", xlim=(x_min, x_max))
    ax.set_title(f"gait: {len(rows)} frames every {interval * 1000:.0f} ms; contacts below the ground "
                 "(black right, grey left)", fontsize=9)
    fig.tight_layout()
    return fig, GaitDrawing(rows, marks["right"], marks["left"])


def timeseries_figure(rollout):
    """Joint angles, neuron outputs and foot contacts against time (at most ~4000 points a line)."""
    every = max(1, len(rollout.data["t"]) // 4000)
    d = {k: v[::every] for k, v in rollout.data.items()}
    fig = new_figure(10, 7)
    ax_joint, ax_neuron, ax_contact = fig.subplots(3, 1, sharex=True)
    t = d["t"]
    for name, style in (("hip_right", RIGHT), ("hip_left", LEFT)):
        ax_joint.plot(t, d[name] - np.pi, label=name.replace("_", " ") + " − π", **style)
    ax_joint.plot(t, d["knee_right"], color="tab:red", label="knee right")
    ax_joint.plot(t, d["knee_left"], color="tab:orange", ls="--", label="knee left")
    ax_joint.set(ylabel="angle (rad)")
    ax_joint.legend(fontsize=7, ncol=4, loc="upper right")
    for unit, color in (("RH", "black"), ("LH", "0.55"), ("RK", "tab:red"), ("LK", "tab:orange")):
        ax_neuron.plot(t, d[f"y_{unit}_F"] - d[f"y_{unit}_E"], color=color, label=f"{unit}: y_F − y_E")
    ax_neuron.set(ylabel="unit output")
    ax_neuron.legend(fontsize=7, ncol=4, loc="upper right")
    ax_contact.fill_between(t, 1.1, 1.1 + d["contact_right"], step="post", color="black", label="right")
    ax_contact.fill_between(t, 0, d["contact_left"], step="post", color="0.55", label="left")
    ax_contact.set(ylabel="contact", xlabel="t (s)", yticks=[0.5, 1.6], yticklabels=["left", "right"])
    fig.tight_layout()
    return fig
