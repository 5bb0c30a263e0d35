"""Offscreen video of a MuJoCo run (MuJoCo's `Renderer`, frames piped to ffmpeg as H.264 MP4)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

from ..config import Config
from ..errors import CpgwalkError
from ..evaluation.simulate import Rollout
from ..files import atomic_write
from .mjcf import DEFAULT_SERVO
from .replay import mujoco_module, run

RENDER_HELP = ("MuJoCo could not render offscreen: it needs EGL (Debian/Ubuntu: apt-get install libegl1 "
               "libgl1-mesa-dri, then MUJOCO_GL=egl) or OSMesa (apt-get install libosmesa6, MUJOCO_GL=osmesa)")


def run_with_video(subject: Any, config: Config, path: str | Path, fps: int = 30, width: int = 640,
                   height: int = 360, **run_options: Any) -> tuple[Rollout, int]:
    """`replay.run` that also writes an MP4 of the side camera at `fps` frames per body second.
    Returns (rollout, frames written). One-line errors without ffmpeg or offscreen rendering."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise CpgwalkError("writing .mp4 needs ffmpeg on the PATH (e.g. apt-get install ffmpeg)")
    mujoco = mujoco_module()
    timestep = run_options.get("timestep", 1e-4)
    servo = run_options.get("servo", DEFAULT_SERVO)
    from .replay import load
    try:
        renderer = mujoco.Renderer(load(config, timestep, servo).model, height, width)
    except Exception as exc:  # MuJoCo raises several kinds when no GL context can be made
        raise CpgwalkError(f"{RENDER_HELP} ({type(exc).__name__})") from None
    run_options.setdefault("record_every", max(1, round(1.0 / (fps * timestep) / 10)))
    out: dict[str, Any] = {}

    def encode(tmp: Path) -> None:
        # into a temporary file beside `path`, renamed over it only when ffmpeg succeeded: a failed video
        # leaves nothing behind and is an error, never a success with a broken or missing file
        cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
               "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", "-vcodec", "libx264", "-f", "mp4", str(tmp)]
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        state = {"next": 0.0, "frames": 0, "broken": False}

        def frame(engine: Any, t: float) -> None:
            if state["broken"] or t + 1e-12 < state["next"]:
                return
            renderer.update_scene(engine.data, camera="side")
            try:
                proc.stdin.write(renderer.render().tobytes())
            except BrokenPipeError:  # ffmpeg has stopped: its exit status and message say why
                state["broken"] = True
                return
            state["next"] += 1.0 / fps
            state["frames"] += 1

        try:
            out["rollout"] = run(subject, config, frames=frame, **run_options)
        finally:
            try:
                proc.stdin.close()
            except BrokenPipeError:
                state["broken"] = True
            err = proc.stderr.read().decode(errors="replace").strip()
            code = proc.wait()
        if code != 0 or state["broken"]:
            last = err.splitlines()[-1] if err else f"exit status {code}"
            raise CpgwalkError(f"ffmpeg could not write the video {str(path)!r}: {last}")
        out["frames"] = state["frames"]

    try:
        atomic_write(Path(path), encode)
    except OSError as exc:  # the temporary file cannot be made: the folder is not writable
        raise CpgwalkError(f"the video {str(path)!r} cannot be written: {exc.strerror or exc}") from None
    finally:
        renderer.close()
    return out["rollout"], out["frames"]
