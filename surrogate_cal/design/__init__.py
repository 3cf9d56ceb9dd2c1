"""Designs of experiments: factorial, central composite, Box-Behnken, Latin hypercube, Sobol (doe)."""
