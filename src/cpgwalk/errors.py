"""Exceptions that carry a one-line message meant for the user."""


class CpgwalkError(Exception):
    """Base class: the message is one line naming the field, the value and what is allowed."""


class ConfigError(CpgwalkError, ValueError):
    """An invalid configuration value, key or file."""


class GenomeError(CpgwalkError, ValueError):
    """A malformed genome or genome file."""


class RunDirError(CpgwalkError):
    """A run directory that cannot be used as asked (exists, missing, inconsistent)."""
