"""Offscreen video of a MuJoCo run (MuJoCo's `Renderer`, frames piped to ffmpeg as H.264 MP4)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

from ..config import Config
from ..errors import CpgwalkError
from ..evaluation.simulate import Rollout
from .mjcf import DEFAULT_SERVO
from .replay import _mujoco, run

RENDER_HELP = ("MuJoCo could not render offscreen: it needs EGL (Debian/Ubuntu: apt-get install libegl1 "
               "libgl1-mesa-dri, then MUJOCO_GL=egl) or OSMesa (apt-get install libosmesa6, MUJOCO_GL=osmesa)")


def run_with_video(subject: Any, config: Config, path: str | Path, fps: int = 30, width: int = 640,
                   height: int = 360, **run_options: Any) -> tuple[Rollout, int]:
    """`replay.run` that also writes an MP4 of the side camera at `fps` frames per body second.
    Returns (rollout, frames written). One-line errors without ffmpeg or offscreen rendering."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise CpgwalkError("writing .mp4 needs ffmpeg on the PATH (e.g. apt-get install ffmpeg)")
    mujoco = _mujoco()
    timestep = run_options.get("timestep", 1e-4)
    servo = run_options.get("servo", DEFAULT_SERVO)
    from .replay import load
    try:
        renderer = mujoco.Renderer(load(config, timestep, servo).model, height, width)
    except Exception as exc:  # MuJoCo raises several kinds when no GL context can be made
        raise CpgwalkError(f"{RENDER_HELP} ({type(exc).__name__})") from None
    cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
           "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", "-vcodec", "libx264", str(path)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    state = {"next": 0.0, "frames": 0}

    def frame(engine: Any, t: float) -> None:
        if t + 1e-12 < state["next"]:
            return
        renderer.update_scene(engine.data, camera="side")
        proc.stdin.write(renderer.render().tobytes())
        state["next"] += 1.0 / fps
        state["frames"] += 1

    run_options.setdefault("record_every", max(1, round(1.0 / (fps * timestep) / 10)))
    try:
        rollout = run(subject, config, frames=frame, **run_options)
    finally:
        proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace").strip()
        code = proc.wait()
        renderer.close()
    if code != 0:
        raise CpgwalkError(f"ffmpeg failed: {err.splitlines()[-1:] if err else code}")
    return rollout, state["frames"]
