"""Reading and writing instances, evaluation sets and plans (format v1).

Instances and evaluation sets are ``.npz`` files: uncompressed zip archives
holding one ``header.json`` member and one ``.npy`` member per array (see
docs/instance-format.md). Plans are small JSON files. Every write goes to a
temporary file in the target folder and is renamed into place, so a crash
never leaves half a file; zip member timestamps are fixed, so the same data
gives the same bytes.

Reading is two steps, as in VRPLIB/PyVRP: :func:`load_dict` only parses the
container, then :func:`instance_from_dict` (or the evaluation/plan twin)
builds the checked object. Every problem is raised as an
:class:`~tasking_opt.exceptions.InvalidInstanceError` naming the file, the
field and the problem.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from . import __version__
from .agility import SlewModel, Transitions, _window_ptr
from .exceptions import (
    InvalidFileError,
    InvalidInstanceError,
    InvalidPlanError,
)
from .instance import (
    FORMAT_VERSION,
    Collects,
    EvaluationSet,
    Instance,
    Metadata,
    Targets,
    Windows,
)
from .plan import Plan

__all__ = [
    "atomic_write",
    "instance_from_dict",
    "load_dict",
    "read",
    "read_evaluation",
    "read_instance",
    "read_plan",
    "write",
]

INSTANCE_FORMAT = "tasking-opt-instance"
EVALUATION_FORMAT = "tasking-opt-evaluation"
PLAN_FORMAT = "tasking-opt-plan"

_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed: same data, same bytes

# array member -> (kind, ndim) ; kind as in instance._array
INSTANCE_ARRAYS: dict[str, tuple[str, int]] = {
    "targets.lat": ("f", 1),
    "targets.lon": ("f", 1),
    "targets.alt": ("f", 1),
    "targets.reward": ("f", 1),
    "windows.target": ("i", 1),
    "windows.start": ("f", 1),
    "windows.end": ("f", 1),
    "collects.target": ("i", 1),
    "collects.window": ("i", 1),
    "collects.start": ("f", 1),
    "collects.end": ("f", 1),
    "collects.los_start": ("f", 2),
    "collects.los_end": ("f", 2),
    "transitions.far": ("i", 1),
    "transitions.ptr": ("I", 1),
    "transitions.window": ("i", 1),
    "transitions.first": ("i", 1),
    "scenarios.feasible": ("b", 2),
}
EVALUATION_ARRAYS: dict[str, tuple[str, int]] = {
    "scenarios.feasible": ("b", 2),
}
_META_KEYS = {"name", "epoch", "horizon", "seed", "generator", "scenario"}


# -- low level ---------------------------------------------------------------
@contextmanager
def atomic_write(path: str | Path, mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; rename it over ``path`` on
    success, delete it on any error.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_write(d / "x.txt", "w") as fh:
    ...     _ = fh.write("hi")
    >>> (d / "x.txt").read_text()
    'hi'
    """
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise InvalidFileError(
            "path", f"folder {path.parent} does not exist", path
        )
    fd, tmp = tempfile.mkstemp(
        dir=path.parent or ".", prefix=f".{path.name}.", suffix=".tmp"
    )
    try:
        # mkstemp makes the file 0600; give it the usual umask-based mode
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _write_container(
    path: str | Path, header: dict[str, Any], arrays: dict[str, np.ndarray]
) -> None:
    header = dict(header)
    header["arrays"] = {
        k: {"dtype": v.dtype.str, "shape": list(v.shape)}
        for k, v in arrays.items()
    }
    text = json.dumps(header, indent=1, sort_keys=True, allow_nan=False)
    with (
        atomic_write(path) as fh,
        zipfile.ZipFile(fh, "w", zipfile.ZIP_STORED) as zf,
    ):
        info = zipfile.ZipInfo("header.json", _ZIP_DATE)
        zf.writestr(info, text.encode())
        for name, arr in arrays.items():
            # streamed: no in-memory copy of a (possibly GB-sized) array
            arr = np.ascontiguousarray(arr)
            big = arr.nbytes + 4096 > zipfile.ZIP64_LIMIT
            info = zipfile.ZipInfo(f"{name}.npy", _ZIP_DATE)
            with zf.open(info, "w", force_zip64=big) as out:
                np.lib.format.write_array(out, arr, allow_pickle=False)


def load_dict(path: str | Path) -> dict[str, Any]:
    """Parse a container file into ``{"header": dict, "arrays": dict}``.

    No domain checks happen here beyond the container itself.

    Raises
    ------
    InvalidFileError
        If the file is missing, not a zip/npz container, or lacks a
        readable ``header.json``.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidFileError("file", "does not exist", path)
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise InvalidFileError(
            "file", f"not a tasking-opt .npz container ({exc})", path
        ) from None
    with zf:
        names = set(zf.namelist())
        if "header.json" not in names:
            raise InvalidFileError("header.json", "member is missing", path)
        try:
            header = json.loads(zf.read("header.json"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InvalidFileError(
                "header.json", f"is not valid JSON ({exc})", path
            ) from None
        if not isinstance(header, dict):
            raise InvalidFileError("header.json", "must be an object", path)
        arrays: dict[str, np.ndarray] = {}
        for member in sorted(names - {"header.json"}):
            if not member.endswith(".npy"):
                raise InvalidFileError(member, "unexpected member", path)
            try:
                # read in place (numpy reads file objects in chunks): a
                # BytesIO copy would double the memory of a large member
                with zf.open(member) as fh:
                    arr = np.lib.format.read_array(fh, allow_pickle=False)
                # frozen, so the instance keeps it without another copy
                arr.setflags(write=False)
                arrays[member[:-4]] = arr
            except (ValueError, OSError, zipfile.BadZipFile) as exc:
                raise InvalidFileError(
                    member[:-4], f"unreadable array ({exc})", path
                ) from None
    return {"header": header, "arrays": arrays}


# -- dict <-> objects ----------------------------------------------------------
def _check_format(header: dict[str, Any], expected: str) -> None:
    fmt = header.get("format")
    if fmt != expected:
        raise InvalidFileError(
            "format", f"expected {expected!r}, found {fmt!r}"
        )
    ver = header.get("format_version")
    if ver != FORMAT_VERSION:
        raise InvalidFileError(
            "format_version",
            f"version {ver!r} is not supported (this package reads "
            f"version {FORMAT_VERSION})",
        )


def _check_arrays(
    arrays: dict[str, np.ndarray], spec: dict[str, tuple[str, int]]
) -> None:
    missing = sorted(set(spec) - set(arrays))
    if missing:
        raise InvalidInstanceError(missing[0], "array is missing")
    extra = sorted(set(arrays) - set(spec))
    if extra:
        raise InvalidInstanceError(extra[0], "unknown array")
    kinds = {"f": "f", "i": "iu", "I": "iu", "b": "b"}
    for name, (kind, ndim) in spec.items():
        arr = arrays[name]
        if arr.size and arr.dtype.kind not in kinds[kind]:
            raise InvalidInstanceError(
                name, f"has dtype {arr.dtype}, expected kind {kinds[kind]!r}"
            )
        if arr.ndim != ndim:
            raise InvalidInstanceError(
                name, f"has shape {arr.shape}, expected {ndim} dimension(s)"
            )


def _meta_from(header: dict[str, Any]) -> Metadata:
    meta = header.get("meta")
    if not isinstance(meta, dict):
        raise InvalidInstanceError("meta", "missing or not an object")
    unknown = sorted(set(meta) - _META_KEYS)
    if unknown:
        raise InvalidInstanceError(f"meta.{unknown[0]}", "unknown field")
    for key in ("name", "epoch", "horizon"):
        if key not in meta:
            raise InvalidInstanceError(f"meta.{key}", "is missing")
    return Metadata(format_version=int(header["format_version"]), **meta)


def _meta_to(meta: Metadata) -> dict[str, Any]:
    return {
        "name": meta.name,
        "epoch": meta.epoch,
        "horizon": meta.horizon,
        "seed": meta.seed,
        "generator": dict(meta.generator),
        "scenario": dict(meta.scenario),
    }


def _number(section: dict[str, Any], key: str, where: str) -> float:
    val = section.get(key)
    if not isinstance(val, int | float) or isinstance(val, bool):
        raise InvalidInstanceError(f"{where}.{key}", "missing or not a number")
    if not math.isfinite(val):
        raise InvalidInstanceError(f"{where}.{key}", "must be finite")
    return float(val)


def instance_from_dict(data: dict[str, Any]) -> Instance:
    """Build a checked :class:`Instance` from :func:`load_dict` output."""
    header, arrays = data["header"], data["arrays"]
    _check_format(header, INSTANCE_FORMAT)
    _check_arrays(arrays, INSTANCE_ARRAYS)
    meta = _meta_from(header)
    ids = header.get("targets", {}).get("id")
    if not isinstance(ids, list):
        raise InvalidInstanceError("targets.id", "missing list of ids")
    agility = header.get("agility")
    if not isinstance(agility, dict):
        raise InvalidInstanceError("agility", "missing or not an object")
    slew = SlewModel(
        rate=_number(agility, "slew_rate", "agility"),
        settle=_number(agility, "settle_time", "agility"),
    )
    a = arrays
    targets = Targets(
        ids, a["targets.lat"], a["targets.lon"], a["targets.alt"],
        a["targets.reward"],
    )
    windows = Windows(a["windows.target"], a["windows.start"], a["windows.end"])
    collects = Collects(
        a["collects.target"], a["collects.window"], a["collects.start"],
        a["collects.end"], a["collects.los_start"], a["collects.los_end"],
    )
    if collects.window.size and (
        collects.window.min() < 0 or collects.window.max() >= len(windows)
    ):
        raise InvalidInstanceError(
            "collects.window", "indices out of range of windows"
        )
    trans = Transitions(
        far=a["transitions.far"],
        ptr=a["transitions.ptr"],
        window=a["transitions.window"],
        first=a["transitions.first"],
        window_ptr=_window_ptr(collects.window, len(windows)),
    )
    return Instance(
        targets, windows, collects, slew, trans, a["scenarios.feasible"], meta
    )


def instance_to_dict(inst: Instance) -> dict[str, Any]:
    """The header and arrays that :func:`write` stores for an instance."""
    t, w, c, tr = inst.targets, inst.windows, inst.collects, inst.transitions
    header = {
        "format": INSTANCE_FORMAT,
        "format_version": FORMAT_VERSION,
        "writer": {"package": "tasking_opt", "version": __version__},
        "meta": _meta_to(inst.meta),
        "targets": {"id": list(t.id)},
        "agility": {
            "slew_rate": inst.slew.rate,
            "settle_time": inst.slew.settle,
        },
        "frames": {"los": "GCRF", "time": "s since meta.epoch (UTC)"},
    }
    arrays = {
        "targets.lat": t.lat, "targets.lon": t.lon, "targets.alt": t.alt,
        "targets.reward": t.reward,
        "windows.target": w.target, "windows.start": w.start,
        "windows.end": w.end,
        "collects.target": c.target, "collects.window": c.window,
        "collects.start": c.start, "collects.end": c.end,
        "collects.los_start": c.los_start, "collects.los_end": c.los_end,
        "transitions.far": tr.far, "transitions.ptr": tr.ptr,
        "transitions.window": tr.window, "transitions.first": tr.first,
        "scenarios.feasible": inst.feasible,
    }
    return {"header": header, "arrays": arrays}


def evaluation_from_dict(data: dict[str, Any]) -> EvaluationSet:
    """Build a checked :class:`EvaluationSet` from :func:`load_dict` output."""
    header, arrays = data["header"], data["arrays"]
    _check_format(header, EVALUATION_FORMAT)
    _check_arrays(arrays, EVALUATION_ARRAYS)
    return EvaluationSet(
        instance_fingerprint=header.get("instance_fingerprint"),  # type: ignore[arg-type]
        feasible=arrays["scenarios.feasible"],
        meta=_meta_from(header),
    )


def evaluation_to_dict(ev: EvaluationSet) -> dict[str, Any]:
    header = {
        "format": EVALUATION_FORMAT,
        "format_version": FORMAT_VERSION,
        "writer": {"package": "tasking_opt", "version": __version__},
        "meta": _meta_to(ev.meta),
        "instance_fingerprint": ev.instance_fingerprint,
    }
    return {"header": header, "arrays": {"scenarios.feasible": ev.feasible}}


def plan_from_dict(data: Any) -> Plan:
    """Build a :class:`Plan` from parsed plan JSON."""
    if not isinstance(data, dict):
        raise InvalidPlanError("plan", "must be a JSON object")
    if data.get("format") != PLAN_FORMAT:
        raise InvalidPlanError(
            "format", f"expected {PLAN_FORMAT!r}, found {data.get('format')!r}"
        )
    if data.get("format_version") != FORMAT_VERSION:
        raise InvalidPlanError(
            "format_version",
            f"version {data.get('format_version')!r} is not supported",
        )
    coll = data.get("collects")
    if not isinstance(coll, list) or not all(
        isinstance(i, int) and not isinstance(i, bool) for i in coll
    ):
        raise InvalidPlanError("collects", "must be a list of integers")
    settings = data.get("settings", {})
    if not isinstance(settings, dict):
        raise InvalidPlanError("settings", "must be an object")
    fp = data.get("instance_fingerprint")
    if fp is not None and not isinstance(fp, str):
        raise InvalidPlanError("instance_fingerprint", "must be a string")
    return Plan(
        np.asarray(coll, dtype=np.int64),
        solver=str(data.get("solver", "")),
        settings=settings,
        instance_fingerprint=fp,
    )


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    return {
        "format": PLAN_FORMAT,
        "format_version": FORMAT_VERSION,
        "solver": plan.solver,
        "settings": dict(plan.settings),
        "instance_fingerprint": plan.instance_fingerprint,
        "collects": [int(i) for i in plan.collects],
    }


# -- public read/write -------------------------------------------------------
def _with_file(fn: Callable[[], Any], path: str | Path) -> Any:
    try:
        return fn()
    except InvalidInstanceError as exc:
        if exc.file is None:
            raise exc.with_file(path) from None
        raise


def read_instance(path: str | Path) -> Instance:
    """Read and check an instance file.

    Raises
    ------
    InvalidInstanceError
        Naming the file, the field and the problem.
    """
    return _with_file(lambda: instance_from_dict(load_dict(path)), path)


def read_evaluation(path: str | Path) -> EvaluationSet:
    """Read and check an evaluation-set file."""
    return _with_file(lambda: evaluation_from_dict(load_dict(path)), path)


def read_plan(path: str | Path) -> Plan:
    """Read a plan JSON file."""
    path = Path(path)

    def parse() -> Plan:
        if not path.is_file():
            raise InvalidFileError("file", "does not exist")
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InvalidPlanError(
                "file", f"is not valid JSON ({exc})"
            ) from None
        return plan_from_dict(data)

    return _with_file(parse, path)


def read(path: str | Path) -> Instance | EvaluationSet | Plan:
    """Read any tasking-opt file, telling its kind from its content."""
    path = Path(path)
    if path.suffix == ".json":
        return read_plan(path)

    def parse() -> Instance | EvaluationSet:
        data = load_dict(path)
        if data["header"].get("format") == EVALUATION_FORMAT:
            return evaluation_from_dict(data)
        return instance_from_dict(data)

    return _with_file(parse, path)


def write(obj: Instance | EvaluationSet | Plan, path: str | Path) -> Path:
    """Write an instance, evaluation set or plan atomically.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    if isinstance(obj, Plan):
        text = json.dumps(plan_to_dict(obj), indent=1, allow_nan=False)
        with atomic_write(path, "w") as fh:
            fh.write(text + "\n")
        return path
    if isinstance(obj, Instance):
        d = instance_to_dict(obj)
    elif isinstance(obj, EvaluationSet):
        d = evaluation_to_dict(obj)
    else:
        raise TypeError(f"cannot write {type(obj).__name__}")
    _write_container(path, d["header"], d["arrays"])
    return path
