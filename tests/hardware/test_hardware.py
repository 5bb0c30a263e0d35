"""The serial path with real pyserial: encodings worked out by hand, a fake servo board on a
pseudo-terminal, pacing, and faults."""

import csv
import math
import os
import select
import threading
import time

import numpy as np
import pytest

from cpgwalk import load_config, networks
from cpgwalk.cli import main
from cpgwalk.errors import ConfigError
from cpgwalk.hardware.calibration import load_calibration, original_calibration
from cpgwalk.hardware.host import joint_trajectory
from cpgwalk.hardware.protocols import PROTOCOLS

UPRIGHT = (math.pi, math.pi, 0.0, 0.0)
LIMITS = (math.pi / 2, math.pi / 2, math.pi / 2, math.pi / 2)


def _frame(protocol, angles, period_ms=20):
    cal = original_calibration()
    return PROTOCOLS[protocol].encode(cal.pulses(angles), [j.channel for j in cal.joints], period_ms)


def test_original_protocol_bytes_by_hand():
    # the original: right hip (θo−π/2)/π·225, left hip 225 − that, right knee 112 − θ/π·225, left knee θ/π·225,
    # with θo = 2π − hip angle; upright: 112.5 -> 112, 112.5 -> 112, 112, 0
    assert _frame("original", UPRIGHT) == bytes([112, 112, 112, 0])
    # hips at π/2 (θo = 3π/2): right 225, left 0; knees at π/2: right 112 − 112.5 -> 0, left 112.5 -> 112
    assert _frame("original", LIMITS) == bytes([225, 0, 0, 112])
    # beyond the joint ranges: clamped to the pulse limits, hence to the same bytes
    assert _frame("original", (0.0, 0.0, 3.0, 3.0))[:2] == bytes([225, 0])


def test_maestro_bytes_by_hand():
    # pulses 1500, 1500, 1496, 600 µs -> targets 6000, 6000, 5984, 2400 quarter-µs
    # 6000 = 46·128 + 112, 5984 = 46·128 + 96, 2400 = 18·128 + 96
    expected = bytes([0x84, 0, 112, 46, 0x84, 1, 112, 46, 0x84, 2, 96, 46, 0x84, 3, 96, 18])
    assert _frame("maestro", UPRIGHT) == expected
    assert PROTOCOLS["maestro"].decode(expected) == [(0, 1500.0), (1, 1500.0), (2, 1496.0), (3, 600.0)]


def test_ssc32_bytes_by_hand():
    assert _frame("ssc32", UPRIGHT) == b"#0P1500#1P1500#2P1496#3P600T20\r"
    assert _frame("ssc32", LIMITS, 40) == b"#0P2400#1P600#2P600#3P1500T40\r"


def test_calibration_file_and_errors(tmp_path):
    text = "\n".join(
        f"[{name}]\nchannel = {ch}\npulse_at_ref = 1500\nref_angle = {ref}\nus_per_rad = 600\ndirection = {d}\n"
        f"min_pulse = 800\nmax_pulse = 2200\n"
        for name, ch, ref, d in (("right_hip", 4, math.pi, 1), ("left_hip", 5, math.pi, -1),
                                 ("right_knee", 6, 0.0, 1), ("left_knee", 7, 0.0, -1)))
    path = tmp_path / "cal.toml"
    path.write_text(text + "[neutral]\nhip = 3.2\nknee = 0.1\n")
    cal = load_calibration(path)
    assert [j.channel for j in cal.joints] == [4, 5, 6, 7]
    assert cal.pulses((math.pi + 0.5, math.pi + 0.5, 0.5, 2.0)) == [1800.0, 1200.0, 1800.0, 800.0]
    assert cal.neutral == (3.2, 3.2, 0.1, 0.1)
    path.write_text(text.replace("direction = 1\n", "direction = 2\n", 1))
    with pytest.raises(ConfigError, match="right_hip.direction"):
        load_calibration(path)
    path.write_text(text.replace("channel = 5", "channel = 4"))
    with pytest.raises(ConfigError, match="own channel"):
        load_calibration(path)
    path.write_text(text.replace("[left_knee]", "[left_kne]"))
    with pytest.raises(ConfigError, match=r"missing table \[left_knee\]"):
        load_calibration(path)


class FakeBoard(threading.Thread):
    """A servo board on the master side of a pty: decodes Maestro frames into joint angles."""

    def __init__(self, master_fd, close_after=None):
        super().__init__(daemon=True)
        self.fd = master_fd
        self.close_after = close_after
        self.buffer = b""
        self.frames = []
        self.stop = False

    def run(self):
        cal = original_calibration()
        proto = PROTOCOLS["maestro"]
        while not self.stop:
            ready, _, _ = select.select([self.fd], [], [], 0.05)
            if not ready:
                continue
            try:
                self.buffer += os.read(self.fd, 4096)
            except OSError:
                return
            while len(self.buffer) >= 16:
                chunk, self.buffer = self.buffer[:16], self.buffer[16:]
                pulses = dict(proto.decode(chunk))
                angles = [j.ref_angle + (pulses[j.channel] - j.pulse_at_ref) / (j.direction * j.us_per_rad)
                          for j in cal.joints]
                self.frames.append(angles)
                if self.close_after is not None and len(self.frames) >= self.close_after:
                    os.close(self.fd)
                    return


def test_end_to_end_over_a_pty_equals_the_simulated_joints(capsys):
    master, slave = os.openpty()
    board = FakeBoard(master)
    board.start()
    rate, run_for, ramp = 50.0, 1.0, 0.2
    try:
        assert main(["hardware", "--preset", "original", "--network", "original-best", "--port", os.ttyname(slave),
                     "--protocol", "maestro", "--rate", "50", "--duration", str(run_for), "--ramp", str(ramp),
                     "--quiet"]) == 0
        time.sleep(0.3)
    finally:
        board.stop = True
        board.join(2)
        os.close(slave)
    got = np.array(board.frames)
    n_ramp, n_gait, n_neutral = int(ramp * rate), int(run_for * rate), int(0.5 * rate)
    assert len(got) == n_ramp + n_gait + n_neutral
    cfg = load_config(preset="original")
    expected = joint_trajectory(networks.original_best().to_params(), cfg, run_for, rate)
    quantum = 0.25 / original_calibration().joints[0].us_per_rad  # a quarter µs in rad
    gait = got[n_ramp:n_ramp + n_gait]
    assert np.abs(gait - expected[1:]).max() <= quantum
    assert np.abs(got[n_ramp - 1] - expected[0]).max() <= quantum       # the ramp ends on the start pose
    assert np.abs(got[-1] - np.array(UPRIGHT)).max() <= quantum           # and it ends in the neutral pose
    assert np.abs(np.diff(gait, axis=0)).max() > 1e-3                     # the joints really moved


def test_pacing_50_hz_for_2_s_without_drift(tmp_path):
    out = tmp_path / "frames.csv"
    assert main(["hardware", "--preset", "original", "--dry-run", str(out), "--duration", "2", "--ramp", "0",
                 "--quiet"]) == 0
    rows = list(csv.DictReader(open(out)))
    gait = [r for r in rows if r["phase"] == "gait"]
    sent = np.array([float(r["t_sent"]) for r in gait])
    due = np.array([float(r["t_scheduled"]) for r in gait])
    assert abs(len(gait) - 100) <= 2
    span = sent[-1] - sent[0]
    assert abs(span - (len(gait) - 1) / 50) < 2 / 50      # within two frames over two seconds
    lateness = sent - due
    assert lateness.min() >= 0 and lateness.max() < 0.02   # no frame early, none a period late
    assert abs(lateness[-10:].mean() - lateness[:10].mean()) < 0.005  # lateness does not accumulate
    assert rows[0]["bytes"] == bytes([112, 112, 112, 0]).hex()


def test_port_closing_mid_run_is_a_clean_error(capsys):
    master, slave = os.openpty()
    board = FakeBoard(master, close_after=20)
    board.start()
    try:
        code = main(["hardware", "--preset", "original", "--port", os.ttyname(slave), "--protocol", "maestro",
                     "--duration", "5", "--ramp", "0.1", "--quiet"])
    finally:
        board.stop = True
        board.join(2)
        os.close(slave)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("cpgwalk: error:") and err.count("\n") == 0
    assert "failed" in err and "neutral pose: attempted" in err


def test_unopenable_port_and_bad_options(capsys):
    assert main(["hardware", "--port", "/dev/no-such-port", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cpgwalk: error: cannot open port") and err.count("\n") == 0
    assert main(["hardware", "--duration", "1"]) == 2
    assert "--port is required" in capsys.readouterr().err
    assert main(["hardware", "--port", "loop://", "--rate", "0"]) == 2
    assert "--rate" in capsys.readouterr().err


def test_pyserial_urls_work_as_ports(capsys):
    assert main(["hardware", "--preset", "original", "--port", "loop://", "--protocol", "ssc32", "--duration", "0.2",
                 "--ramp", "0", "--quiet"]) == 0
    assert "to loop:// via ssc32" in capsys.readouterr().out
