"""Real-time streaming of joint frames to a servo board, paced against a monotonic clock.

Frame k of the stream is due at t0 + k / rate (absolute deadlines: lateness never accumulates).
Phases: `ramp` (slowly from the neutral pose to the network's initial pose), `gait` (the CPG),
`neutral` (slowly back to the neutral pose after the end, Ctrl-C or a serial error, while the
port still works). Every frame is written whole with one write call.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import CpgwalkError
from ..extras import require
from .calibration import Calibration
from .host import HostCpg
from .protocols import Protocol

LATE_FRACTION = 0.1  # a frame sent more than 10 % of a period after its deadline is late


class SerialSink:
    """A pyserial port (device path or URL such as loop://, socket://host:port, spy://...)."""

    def __init__(self, port: str, baudrate: int, timeout: float = 0.5):
        serial = require("serial", "the hardware command")
        self._errors = (serial.SerialException, OSError)
        try:
            self.port = serial.serial_for_url(port, baudrate=baudrate, bytesize=8, parity="N", stopbits=1,
                                              timeout=timeout, write_timeout=timeout)
        except self._errors as exc:
            raise CpgwalkError(f"cannot open port {port!r}: {exc}") from None
        except ValueError as exc:
            raise CpgwalkError(f"cannot open port {port!r}: {exc}") from None
        self.name = port

    def write(self, frame: bytes, row: dict) -> None:
        try:
            written = self.port.write(frame)
        except self._errors as exc:
            raise _PortFailure(f"port {self.name!r} failed: {exc}") from None
        if written is not None and written != len(frame):
            raise _PortFailure(f"port {self.name!r} accepted {written} of {len(frame)} bytes")

    def close(self) -> None:
        try:
            self.port.close()
        except self._errors:
            pass


class DryRunSink:
    """Writes every frame with its timestamps to a CSV file instead of a port."""

    COLUMNS = ("frame", "phase", "t_scheduled", "t_sent", "right_hip", "left_hip", "right_knee", "left_knee",
               "pulse_right_hip", "pulse_left_hip", "pulse_right_knee", "pulse_left_knee", "bytes")

    def __init__(self, path: str | Path):
        self.name = str(path)
        self.fh = open(path, "w", newline="")
        self.writer = csv.DictWriter(self.fh, fieldnames=self.COLUMNS)
        self.writer.writeheader()

    def write(self, frame: bytes, row: dict) -> None:
        self.writer.writerow({**row, "bytes": frame.hex()})

    def close(self) -> None:
        self.fh.close()


class _PortFailure(Exception):
    pass


@dataclass
class StreamStats:
    frames: int = 0
    gait_frames: int = 0
    late: int = 0
    worst_lateness: float = 0.0          # s
    sent_at: list[float] = field(default_factory=list)
    neutral_attempted: bool = False
    neutral_ok: bool = False
    error: str | None = None

    def summary(self, rate: float) -> dict[str, float]:
        """Mean rate (Hz) and percentiles of the interval jitter (ms) between sent frames."""
        t = np.array(self.sent_at)
        out = {"frames": self.frames, "late": self.late, "worst_lateness_ms": 1000 * self.worst_lateness}
        if len(t) > 1:
            intervals = np.diff(t)
            jitter = np.abs(intervals - 1.0 / rate) * 1000
            out.update(mean_rate=(len(t) - 1) / (t[-1] - t[0]), jitter_p50_ms=float(np.percentile(jitter, 50)),
                       jitter_p95_ms=float(np.percentile(jitter, 95)), jitter_p99_ms=float(np.percentile(jitter, 99)),
                       jitter_max_ms=float(jitter.max()))
        return out


def _ramp(start: np.ndarray, end: np.ndarray, frames: int):
    for k in range(1, frames + 1):
        yield start + (end - start) * (k / frames)


def stream(host: HostCpg, calibration: Calibration, protocol: Protocol, sink, rate: float,
           duration: float | None, ramp_seconds: float = 1.0,
           status: Callable[[StreamStats, float], None] | None = None,
           clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> StreamStats:
    """Stream ramp, gait (for `duration` s of CPG time, or until Ctrl-C) and neutral frames."""
    period = 1.0 / rate
    channels = [j.channel for j in calibration.joints]
    stats = StreamStats()
    t0 = clock()
    state = {"k": 0, "angles": np.array(calibration.neutral, dtype=float), "last_status": -1.0}

    def send(angles: np.ndarray, phase: str) -> None:
        k = state["k"]
        due = t0 + k * period
        wait = due - clock()
        if wait > 0:
            sleep(wait)
        pulses = calibration.pulses(angles)
        frame = protocol.encode(pulses, channels, int(round(1000 * period)))
        now = clock()
        sink.write(frame, {"frame": k, "phase": phase, "t_scheduled": f"{due - t0:.6f}", "t_sent": f"{now - t0:.6f}",
                           **{f: f"{a:.6f}" for f, a in zip(("right_hip", "left_hip", "right_knee", "left_knee"),
                                                             angles, strict=True)},
                           **{f"pulse_{f}": f"{p:.2f}" for f, p in zip(("right_hip", "left_hip", "right_knee",
                                                                          "left_knee"), pulses, strict=True)}})
        lateness = now - due
        stats.worst_lateness = max(stats.worst_lateness, lateness)
        if lateness > LATE_FRACTION * period:
            stats.late += 1
        stats.frames += 1
        stats.sent_at.append(now)
        state["k"] = k + 1
        state["angles"] = np.array(angles, dtype=float)
        if status is not None and now - state["last_status"] >= 0.5:
            state["last_status"] = now
            status(stats, now - t0)

    try:
        ramp_frames = max(1, int(round(ramp_seconds * rate)))
        for angles in _ramp(state["angles"], host.initial_pose(), ramp_frames):
            send(angles, "ramp")
        gait_frames = None if duration is None else int(round(duration * rate))
        while gait_frames is None or stats.gait_frames < gait_frames:
            send(host.advance(period), "gait")
            stats.gait_frames += 1
    except KeyboardInterrupt:
        pass  # Ctrl-C ends the gait like --duration does
    except _PortFailure as exc:
        stats.error = str(exc)
    except CpgwalkError as exc:
        stats.error = str(exc)
    finally:
        stats.neutral_attempted = True
        try:
            t0 = max(t0, clock() - state["k"] * period)  # on schedule; re-based only if behind
            for angles in _ramp(state["angles"], np.array(calibration.neutral), max(1, int(round(0.5 * rate)))):
                send(angles, "neutral")
            stats.neutral_ok = True
        except (_PortFailure, KeyboardInterrupt) as exc:
            stats.neutral_ok = False
            if stats.error is None and isinstance(exc, _PortFailure):
                stats.error = str(exc)
    return stats
