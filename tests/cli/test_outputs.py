"""Outputs that lose nothing: an output that is an input, a folder where a
file goes, a path under a regular file or in a folder that cannot be
written is refused with one ``error: PATH: PROBLEM`` line and exit 1,
before any work starts."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tasking_opt import io
from tasking_opt.cli import main

from ..helpers import DATA

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = DATA / "scenarios" / "Ok.toml"


class WorkStarted(Exception):
    """Raised by the stand-ins for the long work of each command."""


@pytest.fixture
def no_work(monkeypatch):
    """Make every command's long work raise, so that a check that comes
    too late fails the test at once instead of running for minutes."""
    import tasking_opt.cli.compare as compare
    import tasking_opt.cli.reproduce as reproduce
    import tasking_opt.cli.solve as solve
    import tasking_opt.engine.generate as generate
    import tasking_opt.studies.spread as spread

    def work(*args, **kwargs):
        raise WorkStarted

    monkeypatch.setattr(generate, "generate", work)
    monkeypatch.setattr(spread, "spread_study", work)
    monkeypatch.setattr(reproduce, "run_study", work)
    monkeypatch.setattr(compare, "run_grid", work)
    monkeypatch.setattr(solve, "solve", work)


def argv(command: str, out: Path, tmp: Path) -> list[str]:
    """A command line of ``command`` that writes to ``out``."""
    inst = tmp / "day.npz"
    if not inst.exists():
        shutil.copy(DATA / "random8.npz", inst)
    return {
        "solve": ["solve", str(inst), "-s", "greedy", "-o", str(out)],
        "generate": ["generate", str(SCENARIO), "-q", "-o", str(out)],
        "run": ["run", "-q", "-o", str(out)],
        "compare": ["compare", str(inst), "-s", "greedy", "-o", str(out)],
        "uncertainty": ["uncertainty", str(ROOT / "models" / "paper.toml"),
                        "-q", "-o", str(out)],
        "reproduce": ["reproduce", "paper", "-q", "-o", str(out)],
    }[command]


def one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_solve_refuses_an_output_that_is_its_input(tmp_path, capsys,
                                                   no_work):
    inst = tmp_path / "day.npz"
    shutil.copy(DATA / "random8.npz", inst)
    before = inst.read_bytes()
    # the same file under another spelling
    other = tmp_path / "sub" / ".." / "day.npz"
    (tmp_path / "sub").mkdir()
    assert main(["solve", str(inst), "-s", "greedy", "-o", str(other)]) == 1
    assert "is also an input of this command" in one_error(capsys)
    assert inst.read_bytes() == before


@pytest.mark.parametrize("flag", ["--evaluation", "--warm-start",
                                  "--config"])
def test_solve_refuses_an_output_that_is_another_input(flag, tmp_path,
                                                       capsys, no_work):
    src = {"--evaluation": DATA / "random8.eval.npz",
           "--warm-start": DATA / "chain3.plan.json",
           "--config": ROOT / "models" / "solvers" / "milp-strong.toml"}
    path = tmp_path / src[flag].name
    shutil.copy(src[flag], path)
    before = path.read_bytes()
    code = main(["solve", str(DATA / "random8.npz"), "-s", "greedy", flag,
                 str(path), "-o", str(path)])
    assert code == 1
    assert f"error: {path}: is also an input" in one_error(capsys)
    assert path.read_bytes() == before


def test_generate_refuses_an_output_that_is_its_scenario(tmp_path, capsys,
                                                         no_work):
    scen = tmp_path / "s.npz"  # a scenario file that happens to end .npz
    scen.write_text(SCENARIO.read_text())
    assert main(["generate", str(scen), "-o", str(scen)]) == 1
    assert "is also an input of this command" in one_error(capsys)
    assert scen.read_text() == SCENARIO.read_text()


@pytest.mark.parametrize("command", ["solve", "generate", "run", "compare",
                                     "uncertainty", "reproduce"])
def test_output_under_a_regular_file_is_one_error_line(command, tmp_path,
                                                       capsys, no_work):
    (tmp_path / "f.txt").write_text("keep")
    out = tmp_path / "f.txt" / "out"
    assert main(argv(command, out, tmp_path)) == 1
    line = one_error(capsys)
    assert "f.txt is a file, not a folder" in line
    assert (tmp_path / "f.txt").read_text() == "keep"


@pytest.mark.parametrize("command", ["run", "compare", "uncertainty",
                                     "reproduce"])
def test_output_folder_that_is_a_file_is_one_error_line(command, tmp_path,
                                                        capsys, no_work):
    out = tmp_path / "f.txt"
    out.write_text("keep")
    assert main(argv(command, out, tmp_path)) == 1
    assert one_error(capsys) == f"error: {out}: is a file, not a folder"
    assert out.read_text() == "keep"


@pytest.mark.parametrize("command, made", [
    ("solve", "out"), ("generate", "out.npz"), ("generate", "out.eval.npz"),
    ("compare", "out/results.csv"), ("uncertainty", "out/figure1.png"),
    ("reproduce", "out/run.json"),
])
def test_output_file_that_is_a_folder_is_one_error_line(
        command, made, tmp_path, capsys, no_work):
    (tmp_path / made).mkdir(parents=True)
    assert main(argv(command, tmp_path / "out", tmp_path)) == 1
    assert one_error(capsys) == (f"error: {tmp_path / made}: is a folder, "
                                 "not a file")


@pytest.mark.parametrize("command", ["solve", "generate", "run", "compare",
                                     "uncertainty", "reproduce"])
def test_output_in_a_folder_that_cannot_be_written_is_one_error_line(
        command, tmp_path, capsys, monkeypatch, no_work):
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    # root may write anywhere: deny through access(), which the check asks
    monkeypatch.setattr(io.os, "access",
                        lambda p, mode: Path(p) != ro and real(p, mode))
    assert main(argv(command, ro / "out", tmp_path)) == 1
    assert f"folder {ro} is not writable" in one_error(capsys)
    assert os.listdir(ro) == []


def test_generate_writes_no_instance_when_the_evaluation_set_cannot_go(
        tmp_path, capsys, no_work):
    """OUT.eval.npz is a folder: refused before generating, OUT.npz not
    written (io.write_together covers a failure during the writes)."""
    (tmp_path / "x.eval.npz").mkdir()
    assert main(["generate", str(SCENARIO), "-o", str(tmp_path / "x")]) == 1
    assert "x.eval.npz: is a folder, not a file" in one_error(capsys)
    assert not (tmp_path / "x.npz").exists()


def test_solve_refuses_an_output_in_a_missing_folder_before_solving(
        tmp_path, capsys, no_work):
    out = tmp_path / "nope" / "p.json"
    assert main(["solve", str(DATA / "random8.npz"), "-s", "greedy", "-o",
                 str(out)]) == 1
    assert f"folder {out.parent} does not exist" in one_error(capsys)


@pytest.mark.parametrize("command", ["solve", "generate", "run", "compare",
                                     "uncertainty", "reproduce"])
def test_a_good_output_passes_the_checks(command, tmp_path, no_work):
    """The control: a fresh path in a writable folder reaches the work."""
    with pytest.raises(WorkStarted):
        main(argv(command, tmp_path / "out", tmp_path))


def test_a_write_that_fails_after_the_checks_is_one_error_line(
        tmp_path, capsys, monkeypatch):
    """The disk fills or a folder's rights change during the solve: the
    operating system's error is one line too, not a traceback."""
    import tasking_opt.cli.solve as solve

    out = tmp_path / "p.json"

    def full(obj, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(solve, "write", full)
    assert main(["solve", str(DATA / "random8.npz"), "-s", "greedy", "-o",
                 str(out)]) == 1
    assert one_error(capsys) == f"error: {out}: No space left on device"
