"""Target lists from CSV or GeoJSON files, and random subsets.

CSV
    A header row naming the columns ``id``, ``lat``, ``lon`` (required) and
    ``reward``, ``alt`` (optional; default 1 and 0 m). Column order is
    free, names are case-insensitive, extra columns are ignored, blank
    lines are skipped. Latitude and longitude are geodetic, deg; ``alt``
    is the height above the WGS84 ellipsoid, m.
GeoJSON
    A ``FeatureCollection`` of ``Point`` features, coordinates
    ``[lon, lat]`` or ``[lon, lat, alt]`` (RFC 7946 order), with properties
    ``id`` (string or integer) and optionally ``reward``.

Every defect raises :class:`~tasking_opt.exceptions.InvalidScenarioError`
naming the file, the row (CSV line or feature index) and the field.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...exceptions import InvalidInstanceError, InvalidScenarioError
from ...instance import Targets

__all__ = ["random_subset", "read_targets"]

_GEOJSON_SUFFIXES = {".geojson", ".json"}


def read_targets(path: str | Path) -> Targets:
    """Read a target list (CSV, or GeoJSON by suffix or content).

    Parameters
    ----------
    path
        ``.csv``, or ``.geojson`` / ``.json``.

    Returns
    -------
    Targets
        In file order.

    Raises
    ------
    InvalidScenarioError
        The file is missing, unreadable or breaks a rule above.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InvalidScenarioError(
            f"{path}: target file not found"
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidScenarioError(f"{path}: cannot read: {exc}") from None
    if path.suffix.lower() in _GEOJSON_SUFFIXES or text.lstrip().startswith(
        "{"
    ):
        rows = _geojson_rows(path, text)
    else:
        rows = _csv_rows(path, text)
    return _to_targets(path, rows)


def random_subset(targets: Targets, n: int, seed: int) -> Targets:
    """``n`` distinct targets drawn uniformly, in their original order.

    Parameters
    ----------
    targets
        The set to draw from.
    n
        How many, ``0 <= n <= len(targets)``.
    seed
        Seed of the NumPy generator (the same seed gives the same subset).

    Returns
    -------
    Targets

    Examples
    --------
    >>> from tasking_opt.engine.targets.wrs2 import wrs2_scenes
    >>> t = wrs2_scenes([60]).to_targets()
    >>> random_subset(t, 3, seed=0).id == random_subset(t, 3, seed=0).id
    True
    """
    if not 0 <= n <= len(targets):
        raise InvalidScenarioError(
            f"targets.count: cannot draw {n} of {len(targets)} targets"
        )
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(len(targets), size=n, replace=False))
    return targets.take(idx)


# A parsed row: (where, id, lat, lon, alt, reward); "where" names the row.
_Row = tuple[str, str, float, float, float, float]


def _fail(path: Path, where: str, problem: str) -> None:
    raise InvalidScenarioError(f"{path}: {where}: {problem}")


def _number(
    path: Path, where: str, field: str, value: Any, default: float | None
) -> float:
    if value is None or (isinstance(value, str) and not value.strip()):
        if default is None:
            _fail(path, where, f"field {field!r} is missing")
        return float(default)
    if isinstance(value, bool):
        _fail(path, where, f"field {field!r} must be a number, got {value}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        _fail(path, where, f"field {field!r} is not a number: {value!r}")
    if not math.isfinite(x):
        _fail(path, where, f"field {field!r} must be finite, got {value!r}")
    return x


def _csv_rows(path: Path, text: str) -> list[_Row]:
    lines = text.splitlines()
    reader = csv.reader(lines)
    try:
        header = next(reader)
    except StopIteration:
        _fail(path, "line 1", "empty file: a header row is required")
    names = [h.strip().lower() for h in header]
    missing = [c for c in ("id", "lat", "lon") if c not in names]
    if missing:
        _fail(
            path,
            "line 1",
            f"header must name columns id, lat, lon (missing: "
            f"{', '.join(missing)}; got {', '.join(header)})",
        )
    dup = sorted({c for c in names if names.count(c) > 1 and c})
    if dup:
        _fail(path, "line 1", f"column {dup[0]!r} appears twice")
    col = {c: names.index(c) for c in ("id", "lat", "lon", "reward", "alt")
           if c in names}
    rows: list[_Row] = []
    for cells in reader:
        where = f"line {reader.line_num}"
        if not any(c.strip() for c in cells):
            continue
        if len(cells) != len(names):
            _fail(
                path, where,
                f"has {len(cells)} fields, the header has {len(names)}",
            )

        got = [cells[col[k]] if k in col else None
               for k in ("id", "lat", "lon", "alt", "reward")]
        rows.append(_row(path, where, *got))
    return rows


def _geojson_rows(path: Path, text: str) -> list[_Row]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        _fail(path, f"line {exc.lineno}", f"not valid JSON: {exc.msg}")
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        _fail(path, "top level", "must be a GeoJSON FeatureCollection")
    features = doc.get("features")
    if not isinstance(features, list):
        _fail(path, "top level", "'features' must be a list")
    rows: list[_Row] = []
    for i, feat in enumerate(features):
        where = f"feature {i}"
        if not isinstance(feat, dict) or feat.get("type") != "Feature":
            _fail(path, where, "must be a GeoJSON Feature")
        geom = feat.get("geometry")
        if not isinstance(geom, dict) or geom.get("type") != "Point":
            kind = geom.get("type") if isinstance(geom, dict) else geom
            _fail(path, where, f"geometry must be a Point, got {kind!r}")
        coords = geom.get("coordinates")
        if not isinstance(coords, Sequence) or not 2 <= len(coords) <= 3:
            _fail(
                path, where,
                "coordinates must be [lon, lat] or [lon, lat, alt]",
            )
        props = feat.get("properties") or {}
        if not isinstance(props, dict):
            _fail(path, where, "properties must be an object")
        ident = props.get("id", feat.get("id"))
        if isinstance(ident, bool) or not isinstance(ident, (str, int)):
            _fail(path, where, "property 'id' (string or integer) is missing")
        alt = coords[2] if len(coords) == 3 else None
        rows.append(_row(path, where, str(ident), coords[1], coords[0], alt,
                         props.get("reward")))
    return rows


def _row(
    path: Path, where: str, ident: Any, lat: Any, lon: Any, alt: Any,
    reward: Any,
) -> _Row:
    ident = "" if ident is None else str(ident).strip()
    if not ident:
        _fail(path, where, "field 'id' is empty")
    la = _number(path, where, "lat", lat, None)
    lo = _number(path, where, "lon", lon, None)
    if not -90.0 <= la <= 90.0:
        _fail(path, where, f"field 'lat' = {la} is not in [-90, 90]")
    if not -180.0 <= lo <= 180.0:
        _fail(path, where, f"field 'lon' = {lo} is not in [-180, 180]")
    h = _number(path, where, "alt", alt, 0.0)
    if not -12e3 <= h <= 10e3:
        _fail(path, where, f"field 'alt' = {h} m is not a ground height")
    rw = _number(path, where, "reward", reward, 1.0)
    if rw < 0:
        _fail(path, where, f"field 'reward' = {rw} is negative")
    return where, ident, la, lo, h, rw


def _to_targets(path: Path, rows: list[_Row]) -> Targets:
    if not rows:
        _fail(path, "targets", "the file lists no targets")
    seen: dict[str, str] = {}
    for where, ident, *_ in rows:
        if ident in seen:
            _fail(path, where, f"id {ident!r} repeats ({seen[ident]})")
        seen[ident] = where
    arr = np.array([r[2:] for r in rows], dtype=np.float64)
    try:
        return Targets(
            tuple(r[1] for r in rows), arr[:, 0], arr[:, 1], arr[:, 2],
            arr[:, 3],
        )
    except InvalidInstanceError as exc:  # pragma: no cover - checked above
        raise InvalidScenarioError(f"{path}: {exc}") from None
