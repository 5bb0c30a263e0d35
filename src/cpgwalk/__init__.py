"""cpgwalk: evolve central-pattern-generator controllers for a five-link planar biped."""

__version__ = "0.1.0"

# Before any of the package's compiled functions is declared (Numba fixes its target machine
# then): 512-bit vectors on AVX-512 CPUs, same results. CPGWALK_VECTOR_WIDTH=256 turns it off.
from .simd import use_wide_vectors as _use_wide_vectors  # noqa: E402

_use_wide_vectors()

from . import networks  # noqa: E402
from .config import Config, load_config  # noqa: E402
from .errors import ConfigError, CpgwalkError, GenomeError, RunDirError  # noqa: E402
from .genome import Network  # noqa: E402
from .simulate import EvaluationResult, Rollout, evaluate, simulate  # noqa: E402


def evolve(*args, **kwargs):
    """Run the GA; see `cpgwalk.evolve.run.evolve`."""
    from .evolve.run import evolve as _evolve
    return _evolve(*args, **kwargs)


__all__ = ["Config", "ConfigError", "CpgwalkError", "EvaluationResult", "GenomeError", "Network", "Rollout",
           "RunDirError", "evaluate", "evolve", "load_config", "networks", "simulate", "__version__"]
