"""The package version, stored in every run directory and genome file."""

__version__ = "0.1.0"
