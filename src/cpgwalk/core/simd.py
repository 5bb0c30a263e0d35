"""Let the compiled core use the CPU's widest vectors (512-bit with AVX-512).

LLVM tunes recent Intel CPUs to prefer 256-bit vectors even where AVX-512 is available.
The population kernel (`cpgwalk.core.lanes`) is vectorised across individuals and runs
about 1.2x faster with 512-bit vectors. Numba fixes its target machine when the first
function is compiled, so `import cpgwalk` does this first thing; it then holds for all Numba
code of the process. Results are the same bit for bit either way: the kernel has no
floating-point reduction, and its fused multiply-adds are explicit (`core.fused`) and round
alike at any width, so the vector width cannot change an individual's arithmetic.
"""

from __future__ import annotations

import os


def use_wide_vectors() -> bool:
    """Make Numba compile for 512-bit vectors on an AVX-512 CPU. Returns True if it set the option.

    Uses only Numba's public configuration (`numba.config.CPU_FEATURES`, the documented
    NUMBA_CPU_FEATURES setting): does nothing when NUMBA_CPU_FEATURES is set, when
    CPGWALK_VECTOR_WIDTH=256, or on a CPU without AVX-512. Numba reads the option when it creates
    its CPU target, at the first compilation in the process; so import cpgwalk before compiling
    other Numba code, or the option comes too late and is ignored (harmlessly: the target and its
    cache keys keep the features they were created with).
    """
    if os.environ.get("NUMBA_CPU_FEATURES") or os.environ.get("CPGWALK_VECTOR_WIDTH") == "256":
        return False
    import llvmlite.binding as llvm
    import numba

    try:
        features = llvm.get_host_cpu_features()
    except RuntimeError:
        return False
    if not features.get("avx512f"):
        return False
    numba.config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"
    return True


def wide_vectors_in_use() -> bool:
    """True when this process compiles for 512-bit vectors (see `use_wide_vectors`)."""
    import numba
    return "-prefer-256-bit" in (numba.config.CPU_FEATURES or "")
