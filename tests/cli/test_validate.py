"""CLI validate: good files pass, each bad file fails with one line."""

from __future__ import annotations

import pytest

from tasking_opt.cli import main

from ..helpers import DATA


def test_validate_good_and_bad(capsys):
    assert main(["validate", str(DATA / "chain3.npz")]) == 0
    code = main(["validate", str(DATA / "chain3.npz"),
                 str(DATA / "bad" / "nan_in_collect_start.npz")])
    captured = capsys.readouterr()
    assert code == 1
    assert "ok:" in captured.out
    assert "collects.start: contains NaN" in captured.err


@pytest.mark.parametrize("bad", sorted(p.name for p in (DATA / "bad").iterdir()))
def test_validate_rejects_each_bad_file(bad, capsys):
    assert main(["validate", str(DATA / "bad" / bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
