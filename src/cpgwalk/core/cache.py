"""Numba's on-disk cache of the compiled core, keyed on all of the core's sources.

Numba keys a cached function on its own source file only, but the kernels inline the step's
arithmetic from other files (`step`, `trig`, `fused`): after an edit of `step.py`, `lanes.py`'s
cached kernels would load stale machine code. The locators here keep the cache where Numba keeps it
(NUMBA_CACHE_DIR when it is set, else the package's __pycache__) and stamp every core function with a
hash of every source file of the core, so that an edit of any of them recompiles all of them.
`install` puts them first among Numba's cache locators; functions outside the core are cached as
Numba does it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import caching

CORE = Path(__file__).resolve().parent
_InTree = getattr(caching, "InTreeCacheLocator", None) or caching._InTreeCacheLocator
_UserDir = getattr(caching, "UserProvidedCacheLocator", None) or caching._UserProvidedCacheLocator
_Impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
_stamp: list[str] = []


def sources_hash() -> str:
    """SHA-256 of the names and contents of every Python source file of the core."""
    digest = hashlib.sha256()
    for path in sorted(CORE.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


class _CoreSources:
    """A locator's stamp: `sources_hash` for every function of the core; no locator for the others."""

    def get_source_stamp(self) -> str:
        if not _stamp:
            _stamp.append(sources_hash())
        return _stamp[0]

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != CORE:
            return None  # not the core's: the next locator
        return super().from_function(py_func, py_file)


class CoreUserDirLocator(_CoreSources, _UserDir):
    """Numba's NUMBA_CACHE_DIR locator, stamped with the core's sources."""


class CoreSourcesLocator(_CoreSources, _InTree):
    """Numba's in-tree (__pycache__) locator, stamped with the core's sources."""


def install() -> None:
    """Put the core's locators first among Numba's cache locators (once)."""
    for locator in (CoreSourcesLocator, CoreUserDirLocator):  # the user's NUMBA_CACHE_DIR first
        if locator not in _Impl._locator_classes:
            _Impl._locator_classes.insert(0, locator)
