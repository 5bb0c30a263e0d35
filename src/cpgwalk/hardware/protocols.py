"""Servo-board protocols: one frame of bytes for the four joints' pulse widths.

Each protocol is a small class with `encode(pulses, channels, period_ms) -> bytes` (pulses in
µs, JOINTS order) and `decode(data) -> list of (channel, pulse µs)` (used by tests and tools).
"""

from __future__ import annotations

import re


class Protocol:
    name = ""
    baudrate = 9600

    def encode(self, pulses: list[float], channels: list[int], period_ms: int) -> bytes:
        raise NotImplementedError

    def decode(self, data: bytes) -> list[tuple[int, float]]:
        raise NotImplementedError


class OriginalProtocol(Protocol):
    """The paper's Basic Stamp 2 interface: 9600 8N1, four bytes a frame (right hip, left hip,
    right knee, left knee; channels are implied by position), byte b -> a (600 + 8 b) µs pulse,
    0-180° over b = 0..225. Bytes are truncated like the original's (byte) cast, within 0..225."""

    name = "original"
    baudrate = 9600

    def encode(self, pulses, channels, period_ms):
        return bytes(int(min(max((p - 600.0) / 8.0, 0.0), 225.0)) for p in pulses)

    def decode(self, data):
        return [(i % 4, 600.0 + 8.0 * b) for i, b in enumerate(data)]


class MaestroProtocol(Protocol):
    """Pololu Maestro compact protocol: 0x84, channel, target (quarter-µs) low 7 bits, high 7 bits."""

    name = "maestro"
    baudrate = 115200

    def encode(self, pulses, channels, period_ms):
        out = bytearray()
        for p, ch in zip(pulses, channels, strict=True):
            target = int(round(p * 4))
            out += bytes((0x84, ch, target & 0x7F, (target >> 7) & 0x7F))
        return bytes(out)

    def decode(self, data):
        out = []
        for i in range(0, len(data) - 3, 4):
            if data[i] != 0x84:
                raise ValueError(f"byte {i} is {data[i]:#x}, expected 0x84")
            out.append((data[i + 1], (data[i + 2] | (data[i + 3] << 7)) / 4.0))
        return out


class Ssc32Protocol(Protocol):
    """Lynxmotion SSC-32 ASCII group move: '#<ch>P<µs>' for each servo, then 'T<ms>' and CR."""

    name = "ssc32"
    baudrate = 115200
    _servo = re.compile(rb"#(\d+)P(\d+)")

    def encode(self, pulses, channels, period_ms):
        body = "".join(f"#{ch}P{int(round(p))}" for p, ch in zip(pulses, channels, strict=True))
        return f"{body}T{int(period_ms)}\r".encode("ascii")

    def decode(self, data):
        return [(int(ch), float(p)) for ch, p in self._servo.findall(data)]


PROTOCOLS = {p.name: p for p in (OriginalProtocol(), MaestroProtocol(), Ssc32Protocol())}
