"""Animations of a simulated gait at real-time speed: GIF (Pillow), MP4 (ffmpeg) and a
self-contained HTML viewer (canvas, play/pause, time slider, speed control)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import CpgwalkError
from ..evaluation.pack import ground_profile
from ..extras import require

FPS = 25  # frames per second of body time: the animations play at real-time speed
KEYS = ("t", "hip_x", "hip_y", "theta1", "knee_right_x", "knee_right_y", "knee_left_x", "knee_left_y",
        "foot_right_x", "foot_right_y", "foot_left_x", "foot_left_y", "contact_right", "contact_left")


def frame_rows(t: np.ndarray, fps: int = FPS) -> np.ndarray:
    """Recorded rows nearest to t = 0, 1/fps, 2/fps, ... up to the end."""
    times = np.arange(int(np.floor(t[-1] * fps + 1e-9)) + 1) / fps
    return np.clip(np.searchsorted(t, times - 1e-12), 0, len(t) - 1)


def frames(rollout, fps: int = FPS) -> dict[str, list[float]]:
    """The trajectory sampled at the animation's frame times."""
    rows = frame_rows(rollout.data["t"], fps)
    return {k: np.round(rollout.data[k][rows], 5).tolist() for k in KEYS}


def _pixels(fr: dict[str, list[float]], i: int, width: int, height: int, scale: float):
    """Map world coordinates of frame i to pixels, the camera following the hip."""
    cx = fr["hip_x"][i]

    def px(x: float, y: float) -> tuple[float, float]:
        return width / 2 + (x - cx) * scale, height - 30 - y * scale
    return px


def render_frames(rollout, cfg: Config, width: int = 640, height: int = 260, fps: int = FPS):
    """Pillow RGB images, one per frame."""
    require("PIL", "animations")
    from PIL import Image, ImageDraw
    fr = frames(rollout, fps)
    scale = 900.0  # pixels per metre
    images = []
    for i in range(len(fr["t"])):
        img = Image.new("RGB", (width, height), "white")
        draw = ImageDraw.Draw(img)
        px = _pixels(fr, i, width, height, scale)
        half = width / 2 / scale
        xs = np.linspace(fr["hip_x"][i] - half, fr["hip_x"][i] + half, 60)
        draw.line([px(x, y) for x, y in zip(xs, ground_profile(cfg, xs), strict=True)], fill=(139, 69, 19),
                  width=2)
        hip = px(fr["hip_x"][i], fr["hip_y"][i])
        for side, color in (("left", (140, 140, 140)), ("right", (0, 0, 0))):
            knee = px(fr[f"knee_{side}_x"][i], fr[f"knee_{side}_y"][i])
            foot = px(fr[f"foot_{side}_x"][i], fr[f"foot_{side}_y"][i])
            draw.line([hip, knee, foot], fill=color, width=4)
            if fr[f"contact_{side}"][i] > 0.5:
                draw.ellipse([foot[0] - 4, foot[1] - 4, foot[0] + 4, foot[1] + 4], fill=color)
        th = fr["theta1"][i]
        top = px(fr["hip_x"][i] - 0.07 * np.sin(th), fr["hip_y"][i] + 0.07 * np.cos(th))
        draw.line([hip, top], fill=(150, 150, 150), width=2)
        draw.text((8, 8), f"t = {fr['t'][i]:.2f} s   x = {fr['hip_x'][i]:.3f} m", fill=(0, 0, 0))
        images.append(img)
    return images


def write_gif(rollout, cfg: Config, path: str | Path, fps: int = FPS) -> int:
    """Animated GIF at real time (1000/fps ms a frame); returns the frame count."""
    images = render_frames(rollout, cfg, fps=fps)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0,
                   optimize=False)
    return len(images)


def write_mp4(rollout, cfg: Config, path: str | Path, fps: int = FPS) -> int:
    """H.264 MP4 through ffmpeg; a one-line error when ffmpeg is not installed."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise CpgwalkError("writing .mp4 needs ffmpeg on the PATH (e.g. apt-get install ffmpeg); "
                           "use --out walk.gif or walk.html instead")
    images = render_frames(rollout, cfg, fps=fps)
    w, h = images[0].size
    cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", str(fps), "-i", "-", "-pix_fmt", "yuv420p", "-vcodec", "libx264", str(path)]
    proc = subprocess.run(cmd, input=b"".join(img.tobytes() for img in images), capture_output=True)
    if proc.returncode != 0:
        raise CpgwalkError(f"ffmpeg failed: {proc.stderr.decode(errors='replace').strip().splitlines()[-1:]}")
    return len(images)


HTML_TEMPLATE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>cpgwalk — __TITLE__</title>
<style>
body { font: 14px system-ui, sans-serif; margin: 16px; color: #222; }
canvas { border: 1px solid #ccc; display: block; margin-bottom: 8px; }
#controls { display: flex; gap: 12px; align-items: center; }
#slider { width: 420px; }
</style></head>
<body data-frames="__N__">
<h3>__TITLE__</h3>
<canvas id="walk" width="900" height="320"></canvas>
<div id="controls">
  <button id="play" type="button">play</button>
  <input id="slider" type="range" min="0" max="__MAX__" value="0" step="1" aria-label="time">
  <label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option>
  <option>2</option><option>4</option></select></label>
  <span id="time">t = 0.000 s</span> <span id="frame">frame 1 / __N__</span>
</div>
<script>const DATA = __DATA__;</script>
<script>
(function () {
  const c = document.getElementById("walk"), g = c.getContext("2d");
  const slider = document.getElementById("slider"), play = document.getElementById("play");
  const speed = document.getElementById("speed"), timeLabel = document.getElementById("time");
  const frameLabel = document.getElementById("frame");
  const F = DATA.frames, N = F.t.length, SCALE = 1100;
  let frame = 0, playing = false, clock = 0, last = null;
  function ground(x) {
    const gx = DATA.ground.x, gy = DATA.ground.y;
    if (x <= gx[0]) return gy[0];
    for (let i = 1; i < gx.length; i++) if (x <= gx[i]) {
      const a = (x - gx[i - 1]) / (gx[i] - gx[i - 1]); return gy[i - 1] + a * (gy[i] - gy[i - 1]);
    }
    return gy[gy.length - 1];
  }
  function draw() {
    const cx = F.hip_x[frame];
    const px = (x, y) => [c.width / 2 + (x - cx) * SCALE, c.height - 40 - y * SCALE];
    g.clearRect(0, 0, c.width, c.height);
    g.strokeStyle = "#8b4513"; g.lineWidth = 2; g.beginPath();
    for (let i = 0; i <= 80; i++) {
      const x = cx + (i / 80 - 0.5) * c.width / SCALE, p = px(x, ground(x));
      i ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1]);
    }
    g.stroke();
    const hip = px(F.hip_x[frame], F.hip_y[frame]);
    for (const [side, color, dash] of [["left", "#8c8c8c", [6, 4]], ["right", "#000", []]]) {
      const k = px(F["knee_" + side + "_x"][frame], F["knee_" + side + "_y"][frame]);
      const f = px(F["foot_" + side + "_x"][frame], F["foot_" + side + "_y"][frame]);
      g.strokeStyle = color; g.lineWidth = 4; g.setLineDash(dash); g.beginPath();
      g.moveTo(hip[0], hip[1]); g.lineTo(k[0], k[1]); g.lineTo(f[0], f[1]); g.stroke(); g.setLineDash([]);
      if (F["contact_" + side][frame] > 0.5) {
        g.fillStyle = color; g.beginPath(); g.arc(f[0], f[1], 5, 0, 7); g.fill();
      }
    }
    const th = F.theta1[frame];
    const top = px(F.hip_x[frame] - 0.07 * Math.sin(th), F.hip_y[frame] + 0.07 * Math.cos(th));
    g.strokeStyle = "#999"; g.lineWidth = 2; g.beginPath();
    g.moveTo(hip[0], hip[1]); g.lineTo(top[0], top[1]); g.stroke();
    slider.value = frame;
    timeLabel.textContent = "t = " + F.t[frame].toFixed(3) + " s";
    frameLabel.textContent = "frame " + (frame + 1) + " / " + N;
  }
  function tick(now) {
    if (!playing) { last = null; return; }
    if (last !== null) clock += (now - last) / 1000 * parseFloat(speed.value);
    last = now;
    frame = Math.min(N - 1, Math.floor(clock * DATA.fps));
    draw();
    if (frame >= N - 1) { playing = false; play.textContent = "play"; return; }
    requestAnimationFrame(tick);
  }
  play.addEventListener("click", () => {
    playing = !playing; play.textContent = playing ? "pause" : "play";
    if (playing) { if (frame >= N - 1) frame = 0; clock = frame / DATA.fps; requestAnimationFrame(tick); }
  });
  slider.addEventListener("input", () => { frame = parseInt(slider.value, 10); clock = frame / DATA.fps; draw(); });
  draw();
})();
</script>
</body></html>
"""


def html_viewer(rollout, cfg: Config, title: str = "gait", fps: int = FPS) -> str:
    """One self-contained HTML page (no external resources) that plays the gait."""
    fr = frames(rollout, fps)
    x_all = np.concatenate([rollout.data["foot_left_x"], rollout.data["foot_right_x"], rollout.data["hip_x"]])
    xs = np.linspace(x_all.min() - 0.5, x_all.max() + 0.5, 400)
    data = {"fps": fps, "frames": fr, "ground": {"x": np.round(xs, 4).tolist(),
                                                 "y": np.round(ground_profile(cfg, xs), 5).tolist()}}
    n = len(fr["t"])
    safe_title = title.replace("&", "&amp;").replace("<", "&lt;")
    return (HTML_TEMPLATE.replace("__DATA__", json.dumps(data, separators=(",", ":")))
            .replace("__TITLE__", safe_title).replace("__N__", str(n)).replace("__MAX__", str(n - 1)))


def write_animation(rollout, cfg: Config, path: str | Path, title: str = "gait") -> int:
    """Write .gif, .mp4 or .html by the file's ending; returns the number of frames."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return write_gif(rollout, cfg, path)
    if suffix == ".mp4":
        return write_mp4(rollout, cfg, path)
    if suffix == ".html":
        page = html_viewer(rollout, cfg, title)
        path.write_text(page)
        return len(frames(rollout)["t"])
    raise CpgwalkError(f"--out {str(path)!r} is invalid: the file must end in .gif, .mp4 or .html")
