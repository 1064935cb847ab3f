"""Progress of the engine's long stages: target selection and the linear
propagation show bars on stderr (they printed nothing), the bars change no
number, and ``progress=False`` keeps them quiet."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tasking_opt.engine.generate import trajectories
from tasking_opt.engine.orbit.initial import initial_state
from tasking_opt.engine.orbit.propagate import PIECE, propagate_eci
from tasking_opt.engine.scenario import default_scenario_path, load_scenario

ONE_HOUR = {"horizon": 3600.0, "planning_scenarios": 2,
            "evaluation_scenarios": 3}


def small(**over):
    """The default scenario over one hour, K = 2, M = 3."""
    return load_scenario(default_scenario_path(), **{**ONE_HOUR, **over})


def test_linear_propagation_shows_progress(capsys):
    trajectories(small(), linear=True, progress=True)
    err = capsys.readouterr().err
    for bar in ("nominal orbit", "STM", "linear map"):
        assert f"{bar}: " in err, err
    assert "/3600 " in err  # the orbit bars count orbit seconds


def test_quiet_linear_propagation_prints_nothing(capsys):
    trajectories(small(), linear=True, progress=False)
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(("integrator", "pieces"), [
    ("rk4", int(np.ceil(3600.0 / PIECE))),
    ("dp54", 1),  # adaptive steps would change at a stop: one call
])
def test_progress_pieces_leave_the_propagation_unchanged(integrator, pieces):
    s = small(force_model={"integrator": integrator, "gravity_degree": 4,
                           "gravity_order": 4, "stm_gravity_degree": 4})
    x0 = initial_state(s)[None]
    ticks: list[float] = []
    cut = propagate_eci(s, x0, tick=ticks.append)
    whole = propagate_eci(s, x0)
    np.testing.assert_array_equal(cut, whole)
    assert len(ticks) == pieces
    assert sum(ticks) == pytest.approx(3600.0)


@pytest.mark.slow
def test_target_selection_shows_progress():
    # a fresh process: the land mask is read once per process
    code = ("from tasking_opt.engine.targets import wrs2_targets; "
            "wrs2_targets(progress=True)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True,
                         text=True, timeout=300, check=True)
    assert "land mask: " in run.stderr
    assert "/1800 " in run.stderr  # rows of the 0.1 deg grid
