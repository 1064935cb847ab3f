"""The command line as a whole: one spelling per idea, argparse errors in
the one-line form, a closed pipe ends quietly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tasking_opt.cli import build_parser, main

from ..helpers import DATA

#: a minimal command line of each command that shows progress
PROGRESS = {
    "generate": ["generate", "s.toml", "-o", "x"],
    "run": ["run"],
    "uncertainty": ["uncertainty", "s.toml", "-o", "d"],
    "reproduce": ["reproduce", "paper", "-o", "d"],
    "compare": ["compare", "x.npz", "-s", "greedy"],
}


@pytest.mark.parametrize("command", sorted(PROGRESS))
@pytest.mark.parametrize("flag", ["--quiet", "-q", "--no-progress"])
def test_every_progress_command_takes_quiet_and_no_progress(command, flag):
    parser = build_parser()
    assert parser.parse_args(PROGRESS[command]).quiet is False
    assert parser.parse_args(PROGRESS[command] + [flag]).quiet is True


@pytest.mark.parametrize("command, default", [
    ("generate", False), ("run", False), ("uncertainty", True)])
def test_linear_and_nonlinear_are_spelt_alike_in_every_command(command,
                                                               default):
    parser = build_parser()
    base = PROGRESS[command]
    assert parser.parse_args(base).linear is default
    assert parser.parse_args([*base, "--linear"]).linear is True
    assert parser.parse_args([*base, "--nonlinear"]).linear is False


def test_linear_and_nonlinear_together_are_refused(capsys):
    assert main(PROGRESS["uncertainty"] + ["--linear", "--nonlinear"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not allowed with argument" in err[0]


@pytest.mark.parametrize("args, problem", [
    (["solve"], "the following arguments are required"),
    (["solve", "x.npz", "-o", "p.json", "--time-limit", "soon"],
     "argument --time-limit: invalid float value: 'soon'"),
    (["nope"], "invalid choice: 'nope'"),
    (["info", "x.npz", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_argparse_errors_are_one_error_line_and_exit_1(args, problem,
                                                       capsys):
    assert main(args) == 1
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: tasking-opt")
    assert problem in err[0] and "--help" in err[0]
    assert "usage:" not in captured.err and captured.out == ""


def test_help_and_version_exit_0(capsys):
    assert main(["--version"]) == 0
    assert main(["info", "--help"]) == 0
    assert "usage: tasking-opt info" in capsys.readouterr().out


def test_a_closed_pipe_gives_no_broken_pipe_traceback():
    """Like ``tasking-opt info FILE | head -0``: the reader is gone before
    the first line is written."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "tasking_opt", "info",
         str(DATA / "random8.npz"), str(DATA / "random8.eval.npz")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 1
    assert "BrokenPipeError" not in err and "Traceback" not in err
    assert err == ""
