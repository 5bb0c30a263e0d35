"""cpgwalk: evolve central-pattern-generator controllers for a five-link planar biped."""

__version__ = "0.1.0"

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
