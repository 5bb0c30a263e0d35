"""Optimizers (the GA of MODEL.md §7) and the run directory."""

from .ga import GAState, GeneticAlgorithm
from .run import EvolutionResult, evolve, read_history

__all__ = ["EvolutionResult", "GAState", "GeneticAlgorithm", "evolve", "read_history"]
