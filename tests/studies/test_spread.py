"""Window start-time spread (paper Figures 1-2): matching, statistics, CLI."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from tasking_opt.cli import main
from tasking_opt.engine.access import WindowSet
from tasking_opt.engine.scenario import default_scenario_path
from tasking_opt.studies.spread import (
    binned_spread,
    match_start_times,
    start_spread,
)


def windows(target, start, duration=100.0, clipped=()) -> WindowSet:
    target = np.asarray(target, np.int32)
    start = np.asarray(start, float)
    clip = np.zeros(target.size, bool)
    clip[list(clipped)] = True
    return WindowSet(
        target, start, start + duration, clip, np.zeros_like(clip)
    )


def test_match_nearest_same_target_within_shift():
    nom = windows([0, 0, 1], [1000.0, 7000.0, 1010.0])
    sample = windows(
        [1, 0, 0, 0], [1012.0, 995.0, 1300.0, 8000.0]
    )
    start, found = match_start_times(nom, [sample], max_shift=600.0)
    # target 0's first pass matches 995 (nearer than 1300); its second pass
    # has no window within 600 s; target 1 matches its own window only
    np.testing.assert_array_equal(found[:, 0], [True, False, True])
    np.testing.assert_array_equal(start[[0, 2], 0], [995.0, 1012.0])


def test_clipped_sample_windows_are_not_matched():
    nom = windows([0], [0.5])
    sample = windows([0], [0.0], clipped=[0])
    _, found = match_start_times(nom, [sample])
    assert not found.any()


def test_spread_is_the_sd_of_the_shifts():
    rng = np.random.default_rng(0)
    nom = windows([0, 1, 2], [100.0, 5000.0, 40000.0])
    scale = np.array([0.1, 2.0, 20.0])
    shifts = rng.normal(size=(50, 1)) * scale
    samples = [windows([0, 1, 2], nom.start + d) for d in shifts]
    sp = start_spread(nom, samples)
    expect = np.std(shifts, axis=0, ddof=1)
    np.testing.assert_allclose(sp.sd, expect, rtol=1e-9)
    assert sp.complete.all() and sp.num_samples == 50
    hours, sd, count = binned_spread(sp, 86400.0, bin_hours=1.0)
    assert hours.size == 24 and count.sum() == 3
    np.testing.assert_allclose(sd[[0, 1, 11]], expect)
    assert np.isnan(sd[5])


def test_missing_and_clipped_windows_left_out():
    nom = windows([0, 1, 2], [0.0, 500.0, 900.0], clipped=[0])
    samples = [windows([1, 2], [501.0, 902.0]), windows([1], [499.0])]
    sp = start_spread(nom, samples)
    # the clipped nominal window is dropped; target 2 is matched once
    np.testing.assert_array_equal(sp.target, [1, 2])
    np.testing.assert_array_equal(sp.matched, [2, 1])
    assert sp.sd[0] == pytest.approx(np.sqrt(2.0))
    assert np.isnan(sp.sd[1])
    _, _, count = binned_spread(sp, 3600.0)
    assert count.sum() == 1


@pytest.fixture(scope="module")
def small_scenario(tmp_path_factory):
    """The embedded default scenario cut to 2 h with two sigma cases."""
    text = default_scenario_path().read_text()
    text = text.replace("horizon = 21600.0", "horizon = 7200.0")
    text += (
        "\n[cases.sigma-100m.uncertainty]\nposition_sigma = 100.0\n"
        "[cases.sigma-1000m.uncertainty]\nposition_sigma = 1000.0\n"
    )
    path = tmp_path_factory.mktemp("unc") / "small.toml"
    path.write_text(text)
    return path


def test_cli_writes_tables_and_figures(small_scenario, tmp_path, capsys):
    out = tmp_path / "fig"
    code = main([
        "uncertainty", str(small_scenario), "-o", str(out), "--targets",
        "80", "--samples", "8", "-q",
    ])
    assert code == 0
    for name in ("start_spread.csv", "start_spread_windows.csv",
                 "figure1.png", "figure2.png"):
        assert (out / name).stat().st_size > 0
    with (out / "start_spread.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["case"] for r in rows} == {"sigma-100m", "sigma-1000m"}
    assert len(rows) == 4  # two 1 h bins per case
    # the paper's 24 h value is only printed at 24 h
    assert all(r["paper_sd_24h_s"] == "" for r in rows)
    sd = {
        r["case"]: float(r["sd_start_s"]) for r in rows
        if r["hour_start"] == "1" and r["sd_start_s"] != "nan"
    }
    if len(sd) == 2:
        # ten times the sigma, about ten times the spread (same draws)
        assert 5 < sd["sigma-1000m"] / sd["sigma-100m"] < 15
    assert "sigma-1000m" in capsys.readouterr().out


def test_cli_rejects_unknown_case(small_scenario, tmp_path, capsys):
    code = main([
        "uncertainty", str(small_scenario), "-o", str(tmp_path),
        "--cases", "sigma-3m",
    ])
    assert code == 1
    assert "no case 'sigma-3m'" in capsys.readouterr().err
