"""Targets: WRS-2 centres, the land/coast set, target files, subsets."""

from __future__ import annotations

import csv
import doctest
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

import tasking_opt.engine.targets.files
import tasking_opt.engine.targets.wrs2
from tasking_opt.engine.targets import (
    DAYTIME_ROWS,
    land_or_coast,
    land_scenes,
    random_subset,
    read_targets,
    scene_centres,
    wrs2_scenes,
    wrs2_targets,
)
from tasking_opt.exceptions import InvalidScenarioError

from ..helpers import DATA

TARGETS = DATA / "targets"
SAMPLES = Path(__file__).parents[3] / "shared" / "data" / "landsat-samples"
EARTH_RADIUS_KM = 6371.0


def unit(lat, lon):
    phi, lam = np.radians(lat), np.radians(lon)
    return np.stack(
        [np.cos(phi) * np.cos(lam), np.cos(phi) * np.sin(lam), np.sin(phi)],
        axis=-1,
    )


@pytest.fixture(scope="module")
def samples() -> np.ndarray:
    """Distinct (lat, lon) of the paper authors' WRS-2 target samples."""
    files = sorted(SAMPLES.glob("landsat_test_*.csv"))
    if not files:
        pytest.skip(f"no sample lists in {SAMPLES}")
    pts = set()
    for f in files:
        with f.open() as fh:
            pts.update(
                (float(r["lat"]), float(r["lon"])) for r in csv.DictReader(fh)
            )
    return np.array(sorted(pts))


@pytest.mark.parametrize(
    "module", [tasking_opt.engine.targets.wrs2, tasking_opt.engine.targets.files]
)
def test_doctests(module):
    assert doctest.testmod(module).failed == 0


def test_grid_size_and_ranges():
    s = wrs2_scenes()
    assert len(s) == 233 * 248
    assert np.abs(s.lat).max() == pytest.approx(81.85, abs=0.05)
    assert (s.lon >= -180).all() and (s.lon < 180).all()
    assert len(set(s.ids)) == len(s)
    assert len(wrs2_scenes(DAYTIME_ROWS)) == 233 * 144


def test_published_reference_points():
    # path 1 crosses the equator (row 60) at 64.60 W; paths go westward
    lat, lon = scene_centres([1, 2, 233], 60)
    np.testing.assert_allclose(lat, 0.0, atol=1e-12)
    np.testing.assert_allclose(
        lon, [-64.60, -64.60 - 360 / 233, -64.60 + 360 / 233], atol=1e-9
    )
    # The USGS path/row of a point near Salisbury, UK (50.14 N, 1.70 W) is
    # path 202 row 25: its centre lies within half a scene of it.
    lat, lon = scene_centres(202, 25)
    d = np.arccos(np.clip(unit(lat, lon) @ unit(50.14, -1.70), -1, 1))
    assert d * EARTH_RADIUS_KM < 90.0
    # row 1 at 80.78 N (geodetic), descending rows move south
    lat, _ = scene_centres(1, np.arange(1, 123))
    assert lat[0] == pytest.approx(80.78, abs=0.02)
    assert (np.diff(lat) < 0).all()


def test_bad_path_or_row():
    with pytest.raises(ValueError, match="paths"):
        scene_centres(0, 60)
    with pytest.raises(ValueError, match="rows"):
        scene_centres(1, 249)


def test_centres_match_authors_samples(samples):
    """Each authors' target is a WRS-2 centre: the nearest computed centre
    is within 1 km (in fact within a metre), and nearly all of them lie in
    the daytime rows."""
    s = wrs2_scenes()
    tree = cKDTree(unit(s.lat, s.lon))
    chord, idx = tree.query(unit(samples[:, 0], samples[:, 1]))
    km = 2 * np.arcsin(chord / 2) * EARTH_RADIUS_KM
    assert km.max() < 1.0
    assert np.median(km) < 1e-3
    daytime = np.isin(s.row[idx], DAYTIME_ROWS)
    assert daytime.mean() > 0.995


def test_land_scene_count():
    scenes = land_scenes()
    # the paper's 16,896 and its authors' 16,986, within 1 %
    assert abs(len(scenes) - 16_896) < 170
    assert np.isin(scenes.row, DAYTIME_ROWS).all()
    # deterministic
    np.testing.assert_array_equal(land_scenes().path, scenes.path)
    targets = wrs2_targets()
    assert len(targets) == len(scenes)
    assert targets.id[0].startswith("wrs2-")


def test_land_scenes_cover_authors_samples(samples):
    """Our rule keeps more than 90 % of the authors' (daytime) scenes."""
    s = land_scenes()
    tree = cKDTree(unit(s.lat, s.lon))
    chord, _ = tree.query(unit(samples[:, 0], samples[:, 1]))
    km = 2 * np.arcsin(chord / 2) * EARTH_RADIUS_KM
    assert (km < 1.0).mean() > 0.9


def test_land_or_coast_rule():
    lat = np.array([48.85, 0.0, 36.0, -75.0, 32.3, -82.0])
    lon = np.array([2.35, -30.0, -35.0, -40.0, -64.8, -170.0])
    # Paris; mid-Atlantic; 1000 km off the Azores; Weddell Sea; Bermuda (a
    # 50 km^2 island); Ross Ice Shelf
    got = land_or_coast(lat, lon)
    np.testing.assert_array_equal(got, [True, False, False, True, True, True])
    got = land_or_coast(lat, lon, antarctic_latitude=-90.0)
    assert not got[3] and not got[5]
    # ~60 km off the French coast: coast at 110 km, not at 20 km
    assert land_or_coast(47.0, -3.0)
    assert not land_or_coast(47.0, -3.0, coast_distance=20e3)
    with pytest.raises(ValueError):
        land_or_coast(0.0, 0.0, coast_distance=-1.0)


def test_scenes_to_targets():
    t = wrs2_scenes([60]).select(np.arange(3)).to_targets(reward=2.0)
    assert t.id == ("wrs2-001-060", "wrs2-002-060", "wrs2-003-060")
    np.testing.assert_array_equal(t.reward, 2.0)
    np.testing.assert_array_equal(t.alt, 0.0)


def test_random_subset():
    t = wrs2_scenes().to_targets()
    a = random_subset(t, 600, seed=0)
    b = random_subset(t, 600, seed=0)
    c = random_subset(t, 600, seed=1)
    assert a == b and a != c
    assert len(set(a.id)) == 600
    # kept in the original order
    pos = [t.id.index(i) for i in a.id[:20]]
    assert pos == sorted(pos)
    assert len(random_subset(t, 0, seed=0)) == 0
    with pytest.raises(InvalidScenarioError, match="cannot draw"):
        random_subset(t, len(t) + 1, seed=0)


def test_read_csv():
    t = read_targets(TARGETS / "ThreeCities.csv")
    assert t.id == ("paris", "nairobi", "lima")
    np.testing.assert_allclose(t.reward, [2.0, 1.0, 0.5])
    t = read_targets(TARGETS / "ReorderedColumnsWithAlt.csv")
    assert t.id == ("sydney", "london")
    np.testing.assert_allclose(t.lat, [-33.8688, 51.5072])
    np.testing.assert_allclose(t.alt, [58.0, 11.0])
    np.testing.assert_allclose(t.reward, 1.0)
    assert read_targets(TARGETS / "NoRewardColumn.csv").reward.tolist() == [
        1.0
    ]


def test_read_geojson():
    t = read_targets(TARGETS / "TwoPoints.geojson")
    assert t.id == ("paris", "7")
    np.testing.assert_allclose(t.lat, [48.8566, -1.2921])
    np.testing.assert_allclose(t.lon, [2.3522, 36.8219])
    np.testing.assert_allclose(t.alt, [0.0, 1795.0])
    np.testing.assert_allclose(t.reward, [2.0, 1.0])


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("MissingHeader.csv", r"line 1: header must name columns"),
        ("MissingLonColumn.csv", r"line 1: .*missing: lon"),
        ("LatNotANumber.csv", r"line 2: field 'lat' is not a number"),
        ("LatNaN.csv", r"line 2: field 'lat' must be finite"),
        ("LatOutOfRange.csv", r"line 2: field 'lat' = 98.0 is not in"),
        ("LonOutOfRange.csv", r"line 2: field 'lon' = 200.0 is not in"),
        ("NegativeReward.csv", r"line 2: field 'reward' = -1.0 is negative"),
        ("DuplicateId.csv", r"line 3: id 'paris' repeats \(line 2\)"),
        ("EmptyId.csv", r"line 2: field 'id' is empty"),
        ("ShortRow.csv", r"line 2: has 2 fields, the header has 3"),
        ("NoTargets.csv", r"lists no targets"),
        ("PolygonGeometry.geojson", r"feature 0: geometry must be a Point"),
        ("FeatureWithoutId.geojson", r"feature 0: property 'id'"),
        ("NotAFeatureCollection.geojson", r"must be a GeoJSON Feature"),
        ("TruncatedJson.geojson", r"not valid JSON"),
        ("OneCoordinate.geojson", r"feature 0: coordinates must be"),
    ],
)
def test_bad_target_files(name, message):
    path = TARGETS / name
    with pytest.raises(InvalidScenarioError, match=message) as info:
        read_targets(path)
    assert str(info.value).startswith(str(path))


def test_missing_file(tmp_path):
    with pytest.raises(InvalidScenarioError, match="not found"):
        read_targets(tmp_path / "nope.csv")


def test_cone_of_a_wrs2_row_is_sane():
    # neighbouring rows are 360/248 deg of orbit arc apart (~161 km)
    lat, lon = scene_centres(100, [30, 31])
    d = np.arccos(np.clip(unit(lat[0], lon[0]) @ unit(lat[1], lon[1]), -1, 1))
    assert d * EARTH_RADIUS_KM == pytest.approx(
        2 * math.pi * EARTH_RADIUS_KM / 248, rel=0.02
    )
