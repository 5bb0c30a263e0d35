"""The command line, `cpgwalk` (see `cpgwalk --help`)."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
