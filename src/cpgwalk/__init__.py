"""cpgwalk: evolve central-pattern-generator controllers for a five-link planar biped.

Layers, each importing only from those below it (checked by import-linter in CI):
``cli`` > ``reproduce`` > ``viz`` | ``hardware`` | ``mujoco`` | ``envs`` > ``analysis`` > ``evolution`` >
``evaluation`` > ``cpg`` > ``config`` > ``core`` > ``spec`` > ``files`` | ``_version`` | ``extras`` > ``errors``.
"""

# Before any of the package's compiled functions is declared (Numba fixes its target machine
# then): 512-bit vectors on AVX-512 CPUs, same results. CPGWALK_VECTOR_WIDTH=256 turns it off.
from .core.simd import use_wide_vectors as _use_wide_vectors

_use_wide_vectors()

from ._version import __version__  # noqa: E402
from .analysis.analyze import analyze  # noqa: E402
from .analysis.gait import GaitAnalysis  # noqa: E402
from .config import Config, load_config  # noqa: E402
from .cpg import networks  # noqa: E402
from .cpg.genome import Network  # noqa: E402
from .errors import ConfigError, CpgwalkError, GenomeError, RunDirError  # noqa: E402
from .evaluation.evaluators import evaluate, make_evaluator  # noqa: E402
from .evaluation.protocol import EvaluationResult  # noqa: E402
from .evaluation.simulate import Rollout, simulate  # noqa: E402
from .evolution.run import EvolutionResult, evolve  # noqa: E402

__all__ = ["Config", "ConfigError", "CpgwalkError", "EvaluationResult", "EvolutionResult", "GaitAnalysis",
           "GenomeError", "Network", "Rollout", "RunDirError", "__version__", "analyze", "evaluate", "evolve",
           "load_config", "make_evaluator", "networks", "simulate"]
