"""Evaluating genomes: `simulate` one (scalar, recording), evaluators for populations behind one
protocol (local threads, Ray, CUDA), and the packing of a configuration for the compiled core."""
