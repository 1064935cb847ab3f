"""Fast heuristics: greedy plans, local search, the MILP's warm start."""
