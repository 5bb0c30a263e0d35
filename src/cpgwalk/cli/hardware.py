"""`cpgwalk hardware`: a network's CPG streamed in real time to a servo-driven walker."""

from __future__ import annotations

import argparse
import sys

from ..errors import ConfigError, CpgwalkError
from ..files import check_output
from .common import (
    add_subject,
    resolve_subject,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    hw = sub.add_parser("hardware", help="run a network's CPG in real time on a servo-driven walker",
                        description="Stream joint positions to a servo board over a serial port (pyserial: "
                                    "device paths and URLs such as loop:// or socket://host:port).")
    add_subject(hw, duration=False)
    hw.add_argument("--port", help="serial port or pyserial URL (not needed with --dry-run)")
    hw.add_argument("--protocol", choices=("original", "maestro", "ssc32"), default="original",
                    help="original: the paper's Basic Stamp board; maestro: Pololu compact; ssc32: Lynxmotion")
    hw.add_argument("--calibration", metavar="FILE.toml", help="per-joint channel and pulse mapping "
                    "(default: the original's mapping on channels 0-3)")
    hw.add_argument("--rate", type=float, default=50.0, help="frames per second (50)")
    hw.add_argument("--speed-scale", type=float, default=1.0,
                    help="sim-to-real scaling of every unit output alike (the paper's linear scaling, 1.0)")
    hw.add_argument("--feedback", choices=("on", "off"), default="on",
                    help="on: feedback from the commanded pose (no sensors); off: open loop")
    hw.add_argument("--ramp", type=float, default=1.0, help="seconds to move from neutral to the start pose (1)")
    hw.add_argument("--baud", type=int, help="baud rate (default: the protocol's: 9600 original, 115200 others)")
    hw.add_argument("--duration", dest="run_for", type=float,
                    help="seconds of gait to stream (default: until Ctrl-C)")
    hw.add_argument("--dry-run", metavar="OUT.csv", help="write the exact frames with timestamps instead of sending")
    hw.add_argument("--quiet", action="store_true", help="no live status line")
    hw.add_argument("--force", action="store_true", help="replace the --dry-run file if it exists")
    hw.add_argument("--any-body", action="store_true", help="stream a genome whose evolved body (genome.body) "
                    "differs from the configured hardware's")
    hw.set_defaults(handler=cmd_hardware)


def cmd_hardware(args: argparse.Namespace) -> int:
    from ..cpg.genome import Network, decode
    from ..hardware.calibration import load_calibration, original_calibration
    from ..hardware.host import HostCpg, check_body
    from ..hardware.protocols import PROTOCOLS
    from ..hardware.stream import DryRunSink, SerialSink, stream
    if not args.rate > 0 or args.rate > 1000:
        raise ConfigError(f"--rate {args.rate} is invalid: must be in (0, 1000] Hz")
    if not args.speed_scale > 0:
        raise ConfigError(f"--speed-scale {args.speed_scale} is invalid: must be > 0")
    if args.run_for is not None and not args.run_for > 0:
        raise ConfigError(f"--duration {args.run_for} is invalid: must be > 0 seconds")
    if args.ramp < 0:
        raise ConfigError(f"--ramp {args.ramp} is invalid: must be >= 0 seconds")
    if not args.dry_run and not args.port:
        raise ConfigError("--port is required (or --dry-run OUT.csv)")
    if args.dry_run:
        check_output(args.dry_run, "--dry-run", overwrite=args.force)
    subject, cfg, label = resolve_subject(args, evolved_body=False)
    if not isinstance(subject, Network):
        check_body(subject, cfg, args.any_body)
    params = subject.to_params() if isinstance(subject, Network) else decode(subject, cfg)[0]
    calibration = load_calibration(args.calibration) if args.calibration else original_calibration()
    protocol = PROTOCOLS[args.protocol]
    host = HostCpg(params, cfg, args.speed_scale, args.feedback == "on")
    if host.unsensed:
        print(f"cpgwalk: note: the host cannot run {'; '.join(host.unsensed)} (they are left out)", file=sys.stderr)
    sink = DryRunSink(args.dry_run) if args.dry_run else SerialSink(args.port, args.baud or protocol.baudrate)

    def status(stats, elapsed: float) -> None:
        if not args.quiet:
            print(f"\r{elapsed:8.2f} s  frames {stats.frames}  late {stats.late}  "
                  f"worst {1000 * stats.worst_lateness:.2f} ms", end="", file=sys.stderr, flush=True)

    try:
        stats = stream(host, calibration, protocol, sink, args.rate, args.run_for, args.ramp, status)
    finally:
        sink.close()
    if not args.quiet:
        print(file=sys.stderr)
    s = stats.summary(args.rate)
    line = (f"{label}: {s['frames']} frames ({stats.gait_frames} of gait) to {sink.name} via {protocol.name}; "
            f"late {s['late']}, worst lateness {s['worst_lateness_ms']:.2f} ms")
    if "mean_rate" in s:
        line += (f"; mean rate {s['mean_rate']:.2f} Hz, jitter p50/p95/p99/max {s['jitter_p50_ms']:.2f}/"
                 f"{s['jitter_p95_ms']:.2f}/{s['jitter_p99_ms']:.2f}/{s['jitter_max_ms']:.2f} ms")
    print(line)
    if stats.error:
        neutral = "sent" if stats.neutral_ok else "attempted, failed"
        raise CpgwalkError(f"{stats.error} (neutral pose: {neutral})")
    return 0
