"""Longest paths on the compact transition structure.

* :mod:`.chains`: the compiled longest-chain DPs (plain and no-return).
* :mod:`.ngchains`: longest chains with ng-memory (the tightest relaxation).
* :mod:`.values`: path values and best paths of an instance.
* :mod:`.lagrangian`: the one Lagrangian subgradient over the target rows.
* :mod:`.paper`: the paper's label-matrix longest path.
"""
