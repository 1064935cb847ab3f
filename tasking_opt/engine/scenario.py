"""Scenario files: TOML settings of one study, read into frozen dataclasses.

A scenario says everything the engine needs to make an instance: the
orbit, the spacecraft, the force model, the orbit uncertainty, the sensor,
the horizon, the targets, how many planning (K) and evaluation (M)
trajectories to sample, and the seed. :func:`load_scenario` reads a TOML
file (or :func:`parse_scenario` a dict), applies a named case and command
line overrides, and checks every value; any problem raises
:class:`~tasking_opt.exceptions.InvalidScenarioError` naming the file, the
field (``orbit.epoch``) and the problem.

Named cases (``[cases.<name>]``) are partial scenarios merged over the base
settings, so one file holds the paper's six uncertainty levels. Named
variants (``[variants.<name>]``) are cases too, loaded by name the same way,
but they are not the file's own cases: studies that run every case skip
them, and instance metadata does not list them, so adding a variant leaves
every existing output unchanged. Units are SI (m, s, kg) and degrees for
angles.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from importlib import resources
from pathlib import Path
from typing import Any

from ..exceptions import InvalidScenarioError

__all__ = [
    "R_EARTH",
    "ForceModel",
    "Orbit",
    "Scenario",
    "Sensor",
    "Spacecraft",
    "SpreadSettings",
    "TargetSource",
    "Uncertainty",
    "default_scenario_path",
    "load_scenario",
    "parse_scenario",
]

# brahe's equatorial radius (bh.R_EARTH); altitude is measured from it so a
# scenario file gives the same semi-major axis whether brahe is imported.
R_EARTH = 6378136.3
GM_EARTH = 3.986004415e14  # m^3/s^2, brahe's GM_EARTH (EGM2008)
MAX_GRAVITY_DEGREE = 120  # EGM2008_120 shipped in the brahe wheel


class _Where:
    """File name carried through the checks, for error messages."""

    def __init__(self, file: str | None) -> None:
        self.file = file

    def fail(self, field: str, problem: str) -> InvalidScenarioError:
        where = f"{self.file}: " if self.file else ""
        err = InvalidScenarioError(f"{where}{field}: {problem}")
        err.field = field  # type: ignore[attr-defined]
        return err


# -- the settings ------------------------------------------------------------
@dataclass(frozen=True)
class Orbit:
    """Initial orbit of the nominal trajectory.

    Parameters
    ----------
    epoch
        ISO-8601 UTC epoch of the initial state, ``t = 0`` of the instance.
    kind
        ``"keplerian"``, ``"cartesian"`` or ``"tle"``.
    elements
        Osculating ``(a m, e, i deg, RAAN deg, argp deg, M deg)``
        (``kind = "keplerian"``).
    state
        GCRF ``(x, y, z m, vx, vy, vz m/s)`` (``kind = "cartesian"``).
    tle
        Two TLE lines (``kind = "tle"``), propagated with SGP4 to ``epoch``.
    """

    epoch: str
    kind: str
    elements: tuple[float, ...] | None = None
    state: tuple[float, ...] | None = None
    tle: tuple[str, str] | None = None


@dataclass(frozen=True)
class Spacecraft:
    """Physical parameters (cannon-ball drag, flat-plate SRP)."""

    mass: float = 100.0
    drag_area: float = 1.0
    drag_coefficient: float = 2.3
    srp_area: float = 1.0
    reflectivity: float = 1.3


@dataclass(frozen=True)
class ForceModel:
    """Force model terms (Table 1 of the paper) and integrator.

    Parameters
    ----------
    gravity_degree, gravity_order
        EGM2008 spherical harmonics degree and order (0 = point mass).
    drag
        Harris-Priester atmospheric drag.
    srp
        Solar radiation pressure with a conical eclipse model.
    sun, moon
        Third-body point masses (analytic low-precision ephemerides).
    relativity
        Post-Newtonian correction.
    integrator
        ``"rk4"`` (fixed step) or ``"dp54"`` (adaptive).
    step
        RK4 step, or DP54 initial step, s.
    stm_gravity_degree
        Degree/order of the model that propagates the state transition
        matrix of the linearised ensemble (the STM costs ~10x a state).
    """

    gravity_degree: int = 120
    gravity_order: int = 120
    drag: bool = True
    srp: bool = True
    sun: bool = True
    moon: bool = True
    relativity: bool = True
    integrator: str = "rk4"
    step: float = 10.0
    stm_gravity_degree: int = 20


@dataclass(frozen=True)
class Uncertainty:
    """Gaussian initial-state error: independent axes, zero mean.

    Parameters
    ----------
    frame
        ``"rtn"`` (radial, along-track, cross-track of the nominal state)
        or ``"eci"`` (GCRF axes).
    position_sigma
        Per-axis position sd, m.
    velocity_sigma
        Per-axis velocity sd, m/s.
    """

    frame: str = "rtn"
    position_sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Sensor:
    """Imaging geometry, collect discretisation and agility."""

    max_off_nadir: float = 50.0
    min_elevation: float = 0.0
    collect_duration: float = 3.0
    collect_step: float = 10.0
    slew_rate: float = 1.0
    settle_time: float = 2.0


@dataclass(frozen=True)
class SpreadSettings:
    """How the window start-time spread study measures a start (``[spread]``).

    Only the spread study (:mod:`tasking_opt.studies.spread`) reads these;
    instances are made with exact window edges whatever they say.

    Parameters
    ----------
    edge_step
        Grid step, s, on which window starts are read: a start becomes the
        first grid epoch (multiples of ``edge_step`` since the epoch) at or
        after it, as a visibility test on a fixed time grid finds it (the
        paper's authors tested visibility on their 1 s orbit grid). 0
        (default): the exact edge.
    statistic
        ``"window-mean"`` (default): the mean over the windows of a bin of
        each window's sd across samples. ``"pooled"``: the sd of every
        (sample window - matched nominal window) start difference whose
        sample window starts in the bin, pooled, as the authors' code
        computes it.
    """

    edge_step: float = 0.0
    statistic: str = "window-mean"


@dataclass(frozen=True)
class TargetSource:
    """Where the targets come from.

    Parameters
    ----------
    source
        ``"wrs2"`` (a random subset of the WRS-2 land/coast scenes),
        ``"file"`` (CSV or GeoJSON) or ``"random"`` (uniform on the sphere).
    count
        Number of targets (``None``: all of them; required for random).
    path
        Target file for ``source = "file"``, resolved against the scenario
        file's folder.
    """

    source: str = "wrs2"
    count: int | None = None
    path: str | None = None


@dataclass(frozen=True)
class Scenario:
    """One fully specified study setting. See :func:`load_scenario`."""

    name: str
    orbit: Orbit
    spacecraft: Spacecraft
    force: ForceModel
    uncertainty: Uncertainty
    sensor: Sensor
    targets: TargetSource
    horizon: float
    grid_step: float = 10.0
    planning_scenarios: int = 10
    evaluation_scenarios: int = 100
    seed: int = 0
    case: str | None = None
    cases: tuple[str, ...] = ()
    file: str | None = None
    spread: SpreadSettings = SpreadSettings()
    variants: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-able settings (stored in every instance's metadata).

        The file's variants are not listed in ``cases``, and the
        ``[spread]`` settings appear only when they differ from the
        defaults, so files made before either existed keep their bytes.
        """
        out = dataclasses.asdict(self)
        out.pop("file")
        out.pop("variants")
        out["cases"] = [c for c in self.cases if c not in self.variants]
        if self.spread == SpreadSettings():
            out.pop("spread")
        return _jsonable(out)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (checked again)."""
        new = dataclasses.replace(self, **changes)
        _check_scenario(new, _Where(self.file))
        return new

    @property
    def semi_major_axis(self) -> float | None:
        if self.orbit.elements is None:
            return None
        return self.orbit.elements[0]


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


# -- schema: accepted keys per table ----------------------------------------
_TOP = {
    "name", "horizon", "grid_step", "planning_scenarios",
    "evaluation_scenarios", "seed", "default_case",
    "orbit", "spacecraft", "force_model", "uncertainty", "sensor",
    "targets", "cases", "spread", "variants",
}
_TABLES = {
    "orbit": {
        "epoch", "altitude", "semi_major_axis", "eccentricity",
        "inclination", "raan", "arg_perigee", "mean_anomaly", "state",
        "tle",
    },
    "spacecraft": {f.name for f in dataclasses.fields(Spacecraft)},
    "force_model": {f.name for f in dataclasses.fields(ForceModel)},
    "uncertainty": {
        "frame", "position_sigma", "velocity_sigma", "sigma_split",
    },
    "sensor": {f.name for f in dataclasses.fields(Sensor)},
    "targets": {"source", "count", "path"},
    "spread": {f.name for f in dataclasses.fields(SpreadSettings)},
}


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _check_keys(w: _Where, table: Mapping[str, Any], allowed: set[str],
                prefix: str) -> None:
    for k in table:
        if k not in allowed:
            near = ", ".join(sorted(allowed))
            raise w.fail(f"{prefix}{k}", f"unknown setting (known: {near})")


def _num(w: _Where, d: Mapping[str, Any], key: str, field: str,
         default: float | None = None, *, lo: float | None = None,
         lo_open: bool = False, hi: float | None = None,
         hi_open: bool = False) -> float:
    if key not in d:
        if default is None:
            raise w.fail(field, "is missing")
        return float(default)
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise w.fail(field, f"must be a number, got {type(v).__name__} "
                     f"{v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise w.fail(field, f"must be finite, got {v}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise w.fail(field, f"must be {'>' if lo_open else '>='} {lo:g}, "
                     f"got {v:g}")
    if hi is not None and (v >= hi if hi_open else v > hi):
        raise w.fail(field, f"must be {'<' if hi_open else '<='} {hi:g}, "
                     f"got {v:g}")
    return v


def _int(w: _Where, d: Mapping[str, Any], key: str, field: str,
         default: int | None, *, lo: int | None = None,
         hi: int | None = None) -> int:
    if key not in d:
        if default is None:
            raise w.fail(field, "is missing")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int):
        raise w.fail(field, f"must be an integer, got {type(v).__name__} "
                     f"{v!r}")
    if lo is not None and v < lo:
        raise w.fail(field, f"must be >= {lo}, got {v}")
    if hi is not None and v > hi:
        raise w.fail(field, f"must be <= {hi}, got {v}")
    return v


def _bool(w: _Where, d: Mapping[str, Any], key: str, field: str,
          default: bool) -> bool:
    v = d.get(key, default)
    if not isinstance(v, bool):
        raise w.fail(field, f"must be true or false, got {v!r}")
    return v


def _choice(w: _Where, d: Mapping[str, Any], key: str, field: str,
            default: str, choices: tuple[str, ...]) -> str:
    v = d.get(key, default)
    if not isinstance(v, str) or v.lower() not in choices:
        raise w.fail(field, f"must be one of {', '.join(choices)}; got {v!r}")
    return v.lower()


def _vec(w: _Where, d: Mapping[str, Any], key: str, field: str, n: int,
         *, lo: float | None = None) -> tuple[float, ...]:
    v = d[key]
    if isinstance(v, int | float) and not isinstance(v, bool):
        v = [v] * n
    if not isinstance(v, list) or len(v) != n:
        raise w.fail(field, f"must be a number or a list of {n} numbers")
    out = tuple(
        _num(w, {"x": x}, "x", f"{field}[{i}]", lo=lo)
        for i, x in enumerate(v)
    )
    return out


def _epoch(w: _Where, v: Any, field: str) -> str:
    if isinstance(v, datetime):  # TOML datetime literal
        dt = v
    elif isinstance(v, str):
        try:
            dt = datetime.fromisoformat(v.replace("Z", "+00:00"))
        except ValueError:
            raise w.fail(field, f"{v!r} is not an ISO-8601 time") from None
    else:
        raise w.fail(field, f"must be an ISO-8601 UTC time, got {v!r}")
    off = dt.utcoffset()
    if off is None or off.total_seconds() != 0:
        raise w.fail(field, f"{v!r} must be UTC (end it with Z)")
    if dt.year < 1962:
        # the EOP series embedded in brahe starts on 1962-01-01
        raise w.fail(field, f"{v!r} is before 1962, the start of the "
                     "embedded Earth orientation data")
    return dt.replace(tzinfo=None).isoformat() + "Z"


# -- sections ----------------------------------------------------------------
def _orbit(w: _Where, d: Mapping[str, Any]) -> Orbit:
    _check_keys(w, d, _TABLES["orbit"], "orbit.")
    if "epoch" not in d:
        raise w.fail("orbit.epoch", "is missing")
    epoch = _epoch(w, d["epoch"], "orbit.epoch")
    kinds = [k for k in ("state", "tle") if k in d]
    kepl = {"altitude", "semi_major_axis"} & set(d)
    if kepl:
        kinds.append("keplerian")
    if len(kinds) != 1:
        raise w.fail(
            "orbit", "give exactly one of altitude/semi_major_axis "
            f"(Keplerian), state (Cartesian) or tle; found {kinds or 'none'}"
        )
    kind = kinds[0]
    if kind == "state":
        st = _vec(w, d, "state", "orbit.state", 6)
        r = math.sqrt(sum(x * x for x in st[:3]))
        if r <= R_EARTH:
            raise w.fail("orbit.state", f"position radius {r:.0f} m is "
                         "inside the Earth")
        return Orbit(epoch, "cartesian", state=st)
    if kind == "tle":
        tle = d["tle"]
        if not (isinstance(tle, list) and len(tle) == 2
                and all(isinstance(x, str) for x in tle)):
            raise w.fail("orbit.tle", "must be a list of the two TLE lines")
        for i, line in enumerate(tle):
            if len(line.rstrip()) != 69 or line[0] != str(i + 1):
                raise w.fail(
                    f"orbit.tle[{i}]",
                    f"is not TLE line {i + 1} (69 characters starting "
                    f"with '{i + 1} ')",
                )
        return Orbit(epoch, "tle", tle=(tle[0], tle[1]))
    if len(kepl) == 2:
        raise w.fail("orbit.altitude",
                     "give altitude or semi_major_axis, not both")
    if "altitude" in d:
        a = R_EARTH + _num(w, d, "altitude", "orbit.altitude", lo=100e3)
    else:
        a = _num(w, d, "semi_major_axis", "orbit.semi_major_axis",
                 lo=R_EARTH + 100e3)
    e = _num(w, d, "eccentricity", "orbit.eccentricity", 0.0, lo=0.0,
             hi=1.0, hi_open=True)
    if a * (1 - e) < R_EARTH + 100e3:
        raise w.fail("orbit.eccentricity",
                     f"perigee {a * (1 - e) - R_EARTH:.0f} m is below 100 km")
    inc = _num(w, d, "inclination", "orbit.inclination", lo=0.0, hi=180.0)
    raan = _num(w, d, "raan", "orbit.raan", 0.0)
    argp = _num(w, d, "arg_perigee", "orbit.arg_perigee", 0.0)
    ma = _num(w, d, "mean_anomaly", "orbit.mean_anomaly", 0.0)
    return Orbit(epoch, "keplerian", elements=(a, e, inc, raan, argp, ma))


def _spacecraft(w: _Where, d: Mapping[str, Any]) -> Spacecraft:
    _check_keys(w, d, _TABLES["spacecraft"], "spacecraft.")
    base = Spacecraft()
    vals = {}
    for f in dataclasses.fields(Spacecraft):
        vals[f.name] = _num(
            w, d, f.name, f"spacecraft.{f.name}", getattr(base, f.name),
            lo=0.0, lo_open=f.name == "mass",
        )
    return Spacecraft(**vals)


def _force(w: _Where, d: Mapping[str, Any]) -> ForceModel:
    _check_keys(w, d, _TABLES["force_model"], "force_model.")
    b = ForceModel()
    p = "force_model."
    deg = _int(w, d, "gravity_degree", p + "gravity_degree",
               b.gravity_degree, lo=0, hi=MAX_GRAVITY_DEGREE)
    order = _int(w, d, "gravity_order", p + "gravity_order", deg, lo=0,
                 hi=MAX_GRAVITY_DEGREE)
    if order > deg:
        raise w.fail(p + "gravity_order",
                     f"order {order} exceeds degree {deg}")
    stm = _int(w, d, "stm_gravity_degree", p + "stm_gravity_degree",
               min(b.stm_gravity_degree, deg), lo=0, hi=MAX_GRAVITY_DEGREE)
    integ = _choice(w, d, "integrator", p + "integrator", b.integrator,
                    ("rk4", "dp54"))
    step = _num(w, d, "step", p + "step", b.step, lo=0.0, lo_open=True,
                hi=600.0)
    flags = {
        k: _bool(w, d, k, p + k, getattr(b, k))
        for k in ("drag", "srp", "sun", "moon", "relativity")
    }
    return ForceModel(deg, order, integrator=integ, step=step,
                      stm_gravity_degree=stm, **flags)


def _uncertainty(w: _Where, d: Mapping[str, Any], a: float | None
                 ) -> Uncertainty:
    _check_keys(w, d, _TABLES["uncertainty"], "uncertainty.")
    p = "uncertainty."
    frame = _choice(w, d, "frame", p + "frame", "rtn", ("rtn", "eci"))
    split = _choice(w, d, "sigma_split", p + "sigma_split", "per-axis",
                    ("per-axis", "total"))
    pos = (_vec(w, d, "position_sigma", p + "position_sigma", 3, lo=0.0)
           if "position_sigma" in d else (0.0, 0.0, 0.0))
    if split == "total":
        # a scalar is the rms of the 3-D error, shared equally by the axes
        if not isinstance(d.get("position_sigma", 0.0), int | float):
            raise w.fail(p + "sigma_split",
                         "'total' needs a scalar position_sigma")
        pos = tuple(x / math.sqrt(3.0) for x in pos)
    vel_raw = d.get("velocity_sigma", 0.0)
    if isinstance(vel_raw, str):
        if vel_raw != "mean-motion":
            raise w.fail(p + "velocity_sigma",
                         "must be a number, a list of 3 or 'mean-motion'")
        if a is None:
            raise w.fail(p + "velocity_sigma", "'mean-motion' needs a "
                         "Keplerian orbit (semi-major axis)")
        n = math.sqrt(GM_EARTH / a**3)
        vel = tuple(x * n for x in pos)
    else:
        vel = _vec(w, {"v": vel_raw}, "v", p + "velocity_sigma", 3, lo=0.0)
    return Uncertainty(frame, pos, vel)  # type: ignore[arg-type]


def _sensor(w: _Where, d: Mapping[str, Any]) -> Sensor:
    _check_keys(w, d, _TABLES["sensor"], "sensor.")
    b, p = Sensor(), "sensor."
    return Sensor(
        max_off_nadir=_num(w, d, "max_off_nadir", p + "max_off_nadir",
                           b.max_off_nadir, lo=0.0, lo_open=True, hi=90.0,
                           hi_open=True),
        min_elevation=_num(w, d, "min_elevation", p + "min_elevation",
                           b.min_elevation, lo=0.0, hi=90.0, hi_open=True),
        collect_duration=_num(w, d, "collect_duration",
                              p + "collect_duration", b.collect_duration,
                              lo=0.0, lo_open=True),
        collect_step=_num(w, d, "collect_step", p + "collect_step",
                          b.collect_step, lo=0.0, lo_open=True),
        slew_rate=_num(w, d, "slew_rate", p + "slew_rate", b.slew_rate,
                       lo=0.0, lo_open=True),
        settle_time=_num(w, d, "settle_time", p + "settle_time",
                         b.settle_time, lo=0.0),
    )


def _targets(w: _Where, d: Mapping[str, Any]) -> TargetSource:
    _check_keys(w, d, _TABLES["targets"], "targets.")
    src = _choice(w, d, "source", "targets.source", "wrs2",
                  ("wrs2", "file", "random"))
    count = (_int(w, d, "count", "targets.count", None, lo=1)
             if "count" in d else None)
    path = d.get("path")
    if src == "file":
        if not isinstance(path, str) or not path:
            raise w.fail("targets.path", "source 'file' needs a path")
        if w.file and not Path(path).is_absolute():
            path = str(Path(w.file).parent / path)
    elif path is not None:
        raise w.fail("targets.path", f"only used with source 'file', not "
                     f"{src!r}")
    if src == "random" and count is None:
        raise w.fail("targets.count", "source 'random' needs a count")
    return TargetSource(src, count, path)


def _spread(w: _Where, d: Mapping[str, Any]) -> SpreadSettings:
    _check_keys(w, d, _TABLES["spread"], "spread.")
    b = SpreadSettings()
    return SpreadSettings(
        edge_step=_num(w, d, "edge_step", "spread.edge_step", b.edge_step,
                       lo=0.0, hi=600.0),
        statistic=_choice(w, d, "statistic", "spread.statistic",
                          b.statistic, ("window-mean", "pooled")),
    )


def _check_scenario(s: Scenario, w: _Where) -> None:
    """Cross-field rules (also run after :meth:`Scenario.replace`)."""
    if not (isinstance(s.seed, int) and not isinstance(s.seed, bool)
            and s.seed >= 0):
        raise w.fail("seed", f"must be an integer >= 0, got {s.seed!r}")
    if s.planning_scenarios < 1:
        raise w.fail("planning_scenarios", "must be >= 1")
    if s.evaluation_scenarios < 1:
        raise w.fail("evaluation_scenarios", "must be >= 1")
    if s.grid_step > s.horizon:
        raise w.fail("grid_step", f"{s.grid_step:g} s exceeds the horizon")
    if s.sensor.collect_duration >= s.horizon:
        raise w.fail("sensor.collect_duration", "exceeds the horizon")


# -- entry points ------------------------------------------------------------
def parse_scenario(
    data: Mapping[str, Any],
    *,
    file: str | Path | None = None,
    case: str | None = None,
    **overrides: Any,
) -> Scenario:
    """Check a scenario dict (parsed TOML) and build the :class:`Scenario`.

    Parameters
    ----------
    data
        The TOML content.
    file
        The file it came from (for messages and relative paths).
    case
        Name of a ``[cases.<name>]`` table to merge over the base settings
        (default: the file's ``default_case``, if any).
    **overrides
        Top-level replacements applied last, e.g. ``seed=3`` or
        ``targets={"source": "wrs2", "count": 600}`` (a table replaces the
        whole table).

    Raises
    ------
    InvalidScenarioError
        Naming the file, the field and the problem.
    """
    w = _Where(None if file is None else str(file))
    if not isinstance(data, Mapping):
        raise w.fail("scenario", "must be a TOML table")
    _check_keys(w, data, _TOP, "")
    cases = data.get("cases", {})
    if not isinstance(cases, Mapping) or not all(
        isinstance(v, Mapping) for v in cases.values()
    ):
        raise w.fail("cases", "must hold [cases.<name>] tables")
    variants = data.get("variants", {})
    if not isinstance(variants, Mapping) or not all(
        isinstance(v, Mapping) for v in variants.values()
    ):
        raise w.fail("variants", "must hold [variants.<name>] tables")
    for name in variants:
        if name in cases:
            raise w.fail(f"variants.{name}", "is also a case name")
    cases = {**cases, **variants}
    if case is None:
        case = data.get("default_case")
        if case is not None and not isinstance(case, str):
            raise w.fail("default_case", "must be a case name")
    merged = _with_case(w, data, cases, case)
    _override(w, merged, overrides)
    s = _build(w, merged, file, case, tuple(cases))
    s = dataclasses.replace(s, variants=tuple(variants))
    _check_scenario(s, w)
    return s


def _with_case(w: _Where, data: Mapping[str, Any],
               cases: Mapping[str, Any], case: str | None) -> dict[str, Any]:
    """The base settings with the named case's tables merged over them."""
    merged = {k: v for k, v in data.items()
              if k not in ("cases", "variants", "default_case")}
    if case is None:
        return merged
    if case not in cases:
        known = ", ".join(cases) or "none"
        raise w.fail("case", f"no case {case!r} (known: {known})")
    ctab = cases[case]
    for k in ctab:
        if k in ("cases", "variants", "default_case") or k not in _TOP:
            raise w.fail(f"cases.{case}.{k}", "unknown setting")
    return _merge(merged, ctab)


def _override(w: _Where, merged: dict[str, Any],
              overrides: Mapping[str, Any]) -> None:
    """Replace top-level settings in place (``None`` keeps the setting);
    then every table must be a table."""
    for k, v in overrides.items():
        if v is None:
            continue
        if k not in _TOP:
            raise w.fail(k, "unknown override")
        merged[k] = v
    for t in _TABLES:
        if t in merged and not isinstance(merged[t], Mapping):
            raise w.fail(t, "must be a table")


def _build(w: _Where, merged: Mapping[str, Any], file: str | Path | None,
           case: str | None, cases: tuple[str, ...]) -> Scenario:
    """Check each table of the merged settings and build the Scenario."""
    if "orbit" not in merged:
        raise w.fail("orbit", "table is missing")
    orbit = _orbit(w, merged["orbit"])
    a = orbit.elements[0] if orbit.elements else None
    horizon = _num(w, merged, "horizon", "horizon", lo=0.0, lo_open=True,
                   hi=30 * 86400.0)
    name = merged.get("name", Path(str(file)).stem if file else "scenario")
    if not isinstance(name, str) or not name:
        raise w.fail("name", "must be a non-empty string")
    return Scenario(
        name=name,
        orbit=orbit,
        spacecraft=_spacecraft(w, merged.get("spacecraft", {})),
        force=_force(w, merged.get("force_model", {})),
        uncertainty=_uncertainty(w, merged.get("uncertainty", {}), a),
        sensor=_sensor(w, merged.get("sensor", {})),
        targets=_targets(w, merged.get("targets", {})),
        horizon=horizon,
        grid_step=_num(w, merged, "grid_step", "grid_step", 10.0, lo=0.0,
                       lo_open=True, hi=60.0),
        planning_scenarios=_int(w, merged, "planning_scenarios",
                                "planning_scenarios", 10, lo=1),
        evaluation_scenarios=_int(w, merged, "evaluation_scenarios",
                                  "evaluation_scenarios", 100, lo=1),
        seed=_int(w, merged, "seed", "seed", 0, lo=0),
        case=case,
        cases=cases,
        file=w.file,
        spread=_spread(w, merged.get("spread", {})),
    )


def load_scenario(
    path: str | Path, case: str | None = None, **overrides: Any
) -> Scenario:
    """Read and check a scenario TOML file.

    Parameters
    ----------
    path
        The ``.toml`` file.
    case
        A named case of the file (``[cases.<name>]``).
    **overrides
        Top-level settings replaced after the case (see
        :func:`parse_scenario`).

    Returns
    -------
    Scenario

    Raises
    ------
    InvalidScenarioError
        If the file is missing, is not TOML, or breaks a rule.

    Examples
    --------
    >>> s = load_scenario(default_scenario_path())
    >>> s.planning_scenarios, s.evaluation_scenarios
    (10, 100)
    """
    path = Path(path)
    w = _Where(str(path))
    if not path.is_file():
        raise w.fail("file", "does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise w.fail("file", f"is not valid TOML ({exc})") from None
    return parse_scenario(data, file=path, case=case, **overrides)


def default_scenario_path() -> Path:
    """The embedded default scenario (small and fast, package data)."""
    return Path(str(resources.files("tasking_opt") / "data" / "default.toml"))
