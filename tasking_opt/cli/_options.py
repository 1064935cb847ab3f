"""Flags several subcommands share, spelled one way everywhere, and the
check of output paths before the work starts."""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path

from ..io import check_output

__all__ = ["add_ensemble_flags", "add_progress_flags", "check_outputs"]


def add_progress_flags(p: argparse.ArgumentParser) -> None:
    """``--quiet``, ``-q`` and ``--no-progress``: one switch (``quiet``)
    under the spellings that commands have used."""
    p.add_argument("--quiet", "-q", "--no-progress", dest="quiet",
                   action="store_true", help="no progress bars")


def add_ensemble_flags(p: argparse.ArgumentParser, *, linear: bool) -> None:
    """``--linear`` / ``--nonlinear``: how the sampled orbits are made.

    Parameters
    ----------
    p
        The subcommand's parser.
    linear
        The command's default.
    """
    g = p.add_mutually_exclusive_group()
    default = " (default)"
    g.add_argument("--linear", dest="linear", action="store_true",
                   help="linearised (STM) ensemble around the nominal "
                   "orbit" + (default if linear else ""))
    g.add_argument("--nonlinear", dest="linear", action="store_false",
                   help="propagate every sampled orbit with the full force "
                   "model" + ("" if linear else default))
    p.set_defaults(linear=linear)


def check_outputs(files: Iterable[Path], *, inputs: Iterable[str | Path |
                  None] = (), folders: Iterable[Path] = (),
                  create: bool = True) -> None:
    """:func:`tasking_opt.io.check_output` for each output file and folder
    of a command, against all of its inputs."""
    ins = [i for i in inputs if i is not None]
    for d in folders:  # first: a bad folder explains its files' problem
        check_output(d, inputs=ins, folder=True)
    for f in files:
        check_output(f, inputs=ins, create=create)
