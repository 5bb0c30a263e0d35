"""Command line: ``cpgwalk COMMAND``, one module per group of commands (each registers its flags beside
its handler); this one assembles the parser and turns every error into one line."""

from __future__ import annotations

import argparse
import os
import sys

from .._version import __version__
from ..errors import CpgwalkError
from . import analyze, archive, evolve, hardware, mujoco, repertoire, show, simulate

DESCRIPTION = ("Evolve Matsuoka CPG controllers for a five-link planar biped "
               "(Baydin, 'Evolution of central pattern generators ...').")
GROUPS = (evolve, simulate, analyze, archive, repertoire, mujoco, hardware, show)


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command (each group's `register`)."""
    parser = argparse.ArgumentParser(prog="cpgwalk", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"cpgwalk {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for group in GROUPS:
        group.register(sub)
    return parser


# options whose value may begin with "-" (a negative range, LO:HI): argparse would take "-1:1" for an option
NEGATIVE_VALUES = ("--slopes",)


def _joined(argv: list[str]) -> list[str]:
    """argv with "--slopes -1:1" written "--slopes=-1:1", the one form argparse reads."""
    out: list[str] = []
    for arg in argv:
        if out and out[-1] in NEGATIVE_VALUES and arg.startswith("-") and arg[1:2].isdigit():
            out[-1] = f"{out[-1]}={arg}"
        else:
            out.append(arg)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_joined(sys.argv[1:] if argv is None else list(argv)))
    if getattr(args, "genome_option", None):  # --genome GENOME, the older form of the positional GENOME
        if args.genome:
            parser.error("give GENOME once: positional or --genome")
        args.genome = args.genome_option
    try:
        return args.handler(args)
    except CpgwalkError as exc:
        print(f"cpgwalk: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output's reader has gone (e.g. `| head`): nothing left to say
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 -- so that the exit flush does not fail again
        return 0
    except KeyboardInterrupt:
        print("cpgwalk: interrupted — the last finished generation is saved; continue with --resume",
              file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"cpgwalk: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
