"""The compiled core: plain arrays and floats in, arrays out.

Nothing here imports plotting, I/O, progress display or cluster code; `cpgwalk.evaluate`
and `cpgwalk.simulate` are the checked public entry points over these kernels.
"""

from .cache import install as _install_cache

_install_cache()  # before any compiled function is declared: the cache keyed on all of the core's sources
