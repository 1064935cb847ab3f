"""CLI calibration: table, files, and one-line errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from tasking_opt.cli import main

from ..helpers import DATA


def test_calibration_writes_its_files_and_prints_brier(tmp_path: Path,
                                                       capsys):
    out = tmp_path / "cal"
    assert main(["calibration", str(DATA / "random8.npz"), "--compare",
                 str(DATA / "random8.npz"), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Brier" in text and "p agreement" in text
    for name in ("calibration.csv", "calibration.md", "calibration.json",
                 "reliability.png"):
        assert (out / name).stat().st_size > 0
    info = json.loads((out / "calibration.json").read_text())
    assert info["evaluation"].endswith("random8.eval.npz")
    a, b = info["sources"]
    assert a["brier"] == b["brier"]  # the same p twice
    assert info["agreement"][0]["cells_equal"] == 1.0
    assert info["agreement"][0]["share_different"] == 0.0
    assert info["agreement"][0]["brier_difference"]["difference"] == 0.0
    assert not list(out.glob("*.tmp*"))


def test_calibration_without_evaluation_set_is_one_error(tmp_path: Path,
                                                         capsys):
    shutil.copy(DATA / "random8.npz", tmp_path / "x.npz")
    assert main(["calibration", str(tmp_path / "x.npz"), "-o",
                 str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no evaluation set" in err[0]
    assert not (tmp_path / "o").exists()


def test_calibration_rejects_other_collects_and_bad_bins(tmp_path: Path,
                                                         capsys):
    assert main(["calibration", str(DATA / "random8.npz"), "--compare",
                 str(DATA / "chain3.npz"), "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not the same collects" in err[0]
    assert main(["calibration", str(DATA / "random8.npz"), "--bins", "0",
                 "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--bins" in err[0]
