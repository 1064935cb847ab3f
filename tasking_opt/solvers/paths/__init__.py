"""Longest paths on the compact transition structure.

* :mod:`.chains`: the compiled longest-chain DPs (plain and no-return).
* :mod:`.ngchains`: longest chains with ng-memory (the tightest relaxation).
* :mod:`.restricted`: the transitions restricted to a subset of collects.
* :mod:`.values`: path values and best paths of an instance.
* :mod:`.lagrangian`: the one Lagrangian subgradient over the target rows.
* :mod:`.paper`: the paper's label-matrix longest path.
"""
