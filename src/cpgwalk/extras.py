"""Optional dependencies: each is imported only by the feature that needs it, through `require`, which
says in one line which extra to install when it is missing."""

from __future__ import annotations

import sys
from types import ModuleType

from .errors import CpgwalkError

# the extra of pyproject.toml that brings each optional library, and the library's name
EXTRAS = {"ray": ("ray", "Ray"), "numba.cuda": ("cuda", "numba-cuda"), "mujoco": ("mujoco", "MuJoCo"),
          "cma": ("cmaes", "pycma"), "ribs": ("qd", "pyribs"), "matplotlib": ("viz", "Matplotlib"),
          "PIL": ("viz", "Pillow"), "serial": ("hardware", "pyserial"), "gymnasium": ("gym", "Gymnasium"),
          "stable_baselines3": ("rl", "stable-baselines3")}


def install_hint(module: str) -> str:
    """`pip install "cpgwalk[EXTRA]"` (or -e ".[EXTRA]" in a checkout) for the library `module`."""
    extra, _ = EXTRAS[module.split(".")[0] if module not in EXTRAS else module]
    return f'pip install "cpgwalk[{extra}]" (in a checkout: pip install -e ".[{extra}]")'


def require(module: str, feature: str) -> ModuleType:
    """The imported `module` (e.g. "ribs", "numba.cuda"); CpgwalkError "FEATURE needs LIBRARY: pip install ..."
    when it is not installed. `feature` says what asked for it (e.g. "--optimizer map-elites")."""
    try:
        __import__(module)  # the import statement's hook, as `import module` would
        return sys.modules[module]
    except ImportError:
        key = module if module in EXTRAS else module.split(".")[0]
        raise CpgwalkError(f"{feature} needs {EXTRAS[key][1]}: {install_hint(key)}") from None
