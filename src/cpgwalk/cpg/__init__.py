"""The controller: genome (gene tables, decoding, genome files) and the named networks."""

from . import networks
from .genome import Network, decode, gene_names, load_genome, save_genome

__all__ = ["Network", "decode", "gene_names", "load_genome", "networks", "save_genome"]
