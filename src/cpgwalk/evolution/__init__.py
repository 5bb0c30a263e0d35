"""Optimizers (the GA of docs/model.md §8) and the run directory."""

from .ga import GAState, GeneticAlgorithm
from .run import EvolutionResult, evolve, read_history

__all__ = ["EvolutionResult", "GAState", "GeneticAlgorithm", "evolve", "read_history"]
