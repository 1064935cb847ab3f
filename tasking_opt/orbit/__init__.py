"""Orbit engine: brahe propagation to Earth-fixed grids, ensembles."""
