"""`cpgwalk config show`: the resolved configuration."""

from __future__ import annotations

import argparse
import sys

from ..config import config_to_toml
from .common import (
    add_config_options,
    resolve_config,
    resolve_subject,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    cfg = sub.add_parser("config", help="show the resolved configuration")
    cfg_sub = cfg.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = cfg_sub.add_parser("show", help="print the fully resolved configuration as TOML")
    show.add_argument("genome", nargs="?", metavar="RUN_DIR|GENOME", help="a run directory or genome file: its "
                      "configuration (the evolved body of genome.body as [body])")
    add_config_options(show)
    cfg.set_defaults(handler=cmd_config)


def cmd_config(args: argparse.Namespace) -> int:
    if getattr(args, "genome", None):  # a run directory or genome file: its configuration and evolved body
        cfg = resolve_subject(args)[1]
    else:
        cfg = resolve_config(args)
    sys.stdout.write(config_to_toml(cfg))
    return 0
