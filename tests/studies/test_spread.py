"""Window start-time spread (paper Figures 1-2): matching, statistics, CLI."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from tasking_opt.cli import main
from tasking_opt.engine.access import WindowSet
from tasking_opt.engine.scenario import default_scenario_path
from tasking_opt.studies.spread import (
    PAPER_FIGURE1_24H,
    binned_spread,
    case_binned,
    grid_starts,
    match_start_times,
    pooled_spread,
    rms_log_error,
    spread_study,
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


def test_grid_starts_moves_each_start_to_the_next_grid_epoch():
    ws = windows([0, 1, 2], [10.2, 11.0, 11.999])
    g = grid_starts(ws, 1.0)
    np.testing.assert_allclose(g.start, [11.0, 11.0, 12.0])
    np.testing.assert_array_equal(g.target, ws.target)
    assert grid_starts(ws, 0.0) is ws
    with pytest.raises(ValueError):
        grid_starts(ws, -1.0)


def test_pooled_spread_pools_every_difference_of_a_bin():
    nom = windows([0, 1], [1000.0, 2000.0])
    # sample windows: target 0 shifted +1, -1; target 1 shifted +3, +3
    samples = [windows([0, 1], [1001.0, 2003.0]),
               windows([1, 0], [2003.0, 999.0])]
    hours, sd, count = pooled_spread(nom, samples, 7200.0)
    assert hours.tolist() == [0.5, 1.5] and count.tolist() == [4, 0]
    # the per-window sds (sqrt 2 and 0) would average 0.71; pooled counts
    # the windows' different mean shifts as spread too
    assert sd[0] == pytest.approx(np.std([1.0, -1.0, 3.0, 3.0], ddof=1))
    assert np.isnan(sd[1])


def test_pooled_spread_bins_by_sample_start_and_matches_by_mid():
    nom = windows([0, 0], [3590.0, 9000.0])
    # starts 20 s later, in the next bin; a window 700 s away has no match
    samples = [windows([0, 0], [3610.0, 9700.0])]
    _, sd, count = pooled_spread(nom, samples, 3 * 3600.0)
    assert count.tolist() == [0, 1, 0]
    assert np.isnan(sd).all()  # one difference has no sd


def test_rms_log_error():
    assert rms_log_error([1.0, 4.0], [1.0, 1.0]) == pytest.approx(
        np.log(4.0) / np.sqrt(2.0))
    assert rms_log_error([0.0, 1.0], [1.0, 1.0]) == np.inf
    with pytest.raises(ValueError):
        rms_log_error([1.0], [1.0, 2.0])


def test_paper_values_are_the_six_cases():
    assert sorted(PAPER_FIGURE1_24H) == [1, 10, 100, 1000, 2500, 5000]
    assert PAPER_FIGURE1_24H[1000] == pytest.approx(21.9, rel=0.01)


def test_cli_variant_reads_starts_on_its_grid_and_pools(tmp_path, capsys):
    """A variant with [spread] runs only when named; its CSV holds the
    pooled statistic of 1 s grid starts."""
    text = default_scenario_path().read_text()
    text = text.replace("horizon = 21600.0", "horizon = 3600.0")
    text += (
        "\n[cases.sigma-100m.uncertainty]\nposition_sigma = 100.0\n"
        "[variants.coarse.uncertainty]\nposition_sigma = 100.0\n"
        "[variants.coarse.spread]\nedge_step = 5.0\nstatistic = \"pooled\"\n"
    )
    path = tmp_path / "v.toml"
    path.write_text(text)
    res = spread_study(path, targets=80, samples=6, progress=False)
    assert [r.case for r in res] == ["sigma-100m"]
    (fine,) = res
    (coarse,) = spread_study(path, cases=["coarse"], targets=80, samples=6,
                             progress=False)
    assert coarse.settings.statistic == "pooled" and coarse.samples
    assert np.all(np.mod(coarse.nominal.start, 5.0) < 1e-6)
    assert fine.nominal is None
    _, sd, count = case_binned(coarse, 3600.0)
    _, expect_sd, expect_count = pooled_spread(coarse.nominal,
                                               coarse.samples, 3600.0)
    np.testing.assert_array_equal(count, expect_count)
    np.testing.assert_array_equal(sd, expect_sd)
    assert count.sum() > 0
    out = tmp_path / "fig"
    code = main(["uncertainty", str(path), "-o", str(out), "--targets", "80",
                 "--samples", "6", "--cases", "coarse", "-q"])
    assert code == 0
    with (out / "start_spread.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == ["coarse"]
    capsys.readouterr()
