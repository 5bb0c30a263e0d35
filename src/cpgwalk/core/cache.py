"""Numba's on-disk cache of the compiled core, keyed on all of the core's sources.

Numba keys a cached function on its own source file only, but the kernels inline the step's
arithmetic from other files (`step`, `trig`, `fused`): after an edit of `step.py`, `lanes.py`'s
cached kernels would load stale machine code. `CoreSourcesLocator` keeps the cache where Numba
keeps it (the package's __pycache__) and stamps every core function with a hash of every source
file of the core, so that an edit of any of them recompiles all of them. `install` puts it first
among Numba's cache locators; functions outside the core are cached as Numba does it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import caching

CORE = Path(__file__).resolve().parent
_InTree = getattr(caching, "InTreeCacheLocator", None) or caching._InTreeCacheLocator
_Impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl


def sources_hash() -> str:
    """SHA-256 of the names and contents of every Python source file of the core."""
    digest = hashlib.sha256()
    for path in sorted(CORE.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


class CoreSourcesLocator(_InTree):
    """Numba's in-tree cache locator with the core's `sources_hash` as every core function's stamp."""

    _stamp: str | None = None

    def get_source_stamp(self) -> str:
        if CoreSourcesLocator._stamp is None:
            CoreSourcesLocator._stamp = sources_hash()
        return CoreSourcesLocator._stamp

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != CORE:
            return None  # not the core's: the next locator
        return super().from_function(py_func, py_file)


def install() -> None:
    """Put CoreSourcesLocator first among Numba's cache locators (once)."""
    if CoreSourcesLocator not in _Impl._locator_classes:
        _Impl._locator_classes.insert(0, CoreSourcesLocator)
