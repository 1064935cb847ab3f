"""Reading and writing instances, evaluation sets and plans (format v4).

An instance with onboard resources (stations, downlinks, eclipses, each
satellite's storage and power) is written as version 4, with its
evaluation sets and its plans that downlink; everything else is written
as version 3 (plans of one sequence as version 2), byte for byte as before
resources existed. Readers take versions 1 to 4.

Instances and evaluation sets are ``.npz`` files: zip archives holding one
``header.json`` member and one ``.npy`` member per array (see
docs/instance-format.md); members are stored, except the transition arrays
of very dense days, which are deflated. Plans are small JSON files. Every
write goes to a temporary file in the target folder and is renamed into
place, so a crash never leaves half a file; zip member timestamps are fixed,
so the same data gives the same bytes.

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
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numba
import numpy as np

from ._version import __version__
from .ephemeris import Ephemeris
from .exceptions import (
    InvalidFileError,
    InvalidInstanceError,
    InvalidPlanError,
    TaskingError,
)
from .instance import (
    FORMAT_VERSION,
    ONBOARD_FORMAT_VERSION,
    READABLE_VERSIONS,
    Collects,
    EvaluationSet,
    Instance,
    Metadata,
    Targets,
    Windows,
)
from .onboard import Downlinks, Eclipses, Onboard, Resources, Stations
from .plan import Plan
from .satellites import Satellites
from .transitions import SlewModel, Transitions, window_ptr

__all__ = [
    "OutputPathError",
    "PackedTransitions",
    "atomic_write",
    "check_output",
    "concatenate_packed",
    "evaluation_to_dict",
    "instance_from_dict",
    "instance_to_dict",
    "load_dict",
    "pack_transitions",
    "read",
    "read_evaluation",
    "read_instance",
    "read_plan",
    "write",
    "write_containers_together",
    "write_together",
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
    "windows.satellite": ("i", 1),
    "windows.target": ("i", 1),
    "windows.start": ("f", 1),
    "windows.end": ("f", 1),
    "collects.satellite": ("i", 1),
    "collects.target": ("i", 1),
    "collects.window": ("i", 1),
    "collects.start": ("f", 1),
    "collects.end": ("f", 1),
    "collects.los_start": ("f", 2),
    "collects.los_end": ("f", 2),
    "transitions.far": ("i", 1),
    "transitions.ptr": ("I", 1),
    "transitions.window_step": ("i", 1),
    "transitions.first_offset": ("i", 1),
    "scenarios.feasible": ("b", 2),
}
# version 2 held one satellite: no satellite arrays (agility in the header)
_V2_INSTANCE_ARRAYS = {
    k: v for k, v in INSTANCE_ARRAYS.items()
    if k not in ("windows.satellite", "collects.satellite")
}
# version 1 stored the transition windows and first followers as they are
_V1_INSTANCE_ARRAYS = {
    **{k: v for k, v in _V2_INSTANCE_ARRAYS.items()
       if k not in ("transitions.window_step", "transitions.first_offset")},
    "transitions.window": ("i", 1),
    "transitions.first": ("i", 1),
}
#: Version-4 members, all required in a version-4 instance: the onboard
#: resources' activity tables (:mod:`tasking_opt.onboard`). They are small
#: (a few thousand rows a day), so they are always written whole.
ONBOARD_ARRAYS: dict[str, tuple[str, int]] = {
    "downlinks.satellite": ("i", 1),
    "downlinks.station": ("i", 1),
    "downlinks.start": ("f", 1),
    "downlinks.end": ("f", 1),
    "downlinks.los_start": ("f", 2),
    "downlinks.los_end": ("f", 2),
    "downlinks.feasible": ("b", 2),
    "eclipses.satellite": ("i", 1),
    "eclipses.start": ("f", 1),
    "eclipses.end": ("f", 1),
}
_ARRAYS_OF_VERSION = {1: _V1_INSTANCE_ARRAYS, 2: _V2_INSTANCE_ARRAYS,
                      3: INSTANCE_ARRAYS,
                      4: {**INSTANCE_ARRAYS, **ONBOARD_ARRAYS}}
#: Optional v3 members, all or none: the nominal ephemeris of the
#: satellites (for exports and maps; planners never read it).
EPHEMERIS_ARRAYS: dict[str, tuple[str, int]] = {
    "ephemeris.satellite": ("i", 1),
    "ephemeris.t": ("f", 1),
    "ephemeris.position": ("f", 2),
    "ephemeris.velocity": ("f", 2),
}
#: The fields of the satellites table in header.json (v3).
SATELLITE_FIELDS = ("name", "slew_rate", "settle_time", "orbit_source")
#: The fields of the stations table in header.json (v4).
STATION_FIELDS = ("name", "latitude", "longitude", "height", "min_elevation")
#: Members larger than this are deflated (level 1): the transition arrays of
#: a 17,000-target day would be gigabytes stored. Smaller ones stay stored,
#: so their bytes do not depend on the zlib build.
DEFLATE_MIN_BYTES = 1 << 26
_CHUNK = 1 << 20  # entries per batch: cache-sized, and bounds temporaries
EVALUATION_ARRAYS: dict[str, tuple[str, int]] = {
    "scenarios.feasible": ("b", 2),
}
#: The evaluation set of an instance with onboard resources (v4) also
#: holds its downlinks' feasibility in the held-out scenarios.
_ONBOARD_EVALUATION_ARRAYS = {**EVALUATION_ARRAYS,
                              "downlinks.feasible": ("b", 2)}
_META_KEYS = {"name", "epoch", "horizon", "seed", "generator", "scenario"}


# -- low level ---------------------------------------------------------------
class OutputPathError(TaskingError, OSError):
    """An output path that cannot take the file or folder a command writes.

    Parameters
    ----------
    path
        The output path.
    problem
        What is wrong with it, as a short phrase.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{path}: {problem}")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return a.resolve() == b.resolve()


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    while not (path.exists() or path.is_symlink()) and path != path.parent:
        path = path.parent
    return path


def check_output(
    path: str | Path,
    *,
    inputs: Iterable[str | Path | None] = (),
    folder: bool = False,
    create: bool = True,
) -> Path:
    """Refuse an output path before any work is done on it.

    Parameters
    ----------
    path
        Where a command will write a file (or, with ``folder``, a folder).
    inputs
        The command's input files; the output may be none of them, so that
        writing it never destroys what the command read (``None`` entries
        are skipped).
    folder
        ``path`` is a folder the command fills.
    create
        Missing folders on the way are created by the writer; else the
        folder holding ``path`` must exist already.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputPathError
        If ``path`` is an input, a folder where a file is wanted (or the
        reverse), lies under a regular file, or its folder is missing (with
        ``create=False``) or not writable.

    Examples
    --------
    >>> check_output("out/plan.json", inputs=["out/day.npz"])
    PosixPath('out/plan.json')
    >>> try:
    ...     check_output("day.npz", inputs=["./day.npz"])
    ... except OutputPathError as exc:
    ...     print(exc)
    day.npz: is also an input of this command; choose another output
    """
    path = Path(path)
    for inp in inputs:
        if inp is not None and _same_file(path, Path(inp)):
            raise OutputPathError(
                path, "is also an input of this command; choose another "
                "output")
    if path.is_dir() and not folder:
        raise OutputPathError(path, "is a folder, not a file")
    if path.exists() and folder and not path.is_dir():
        raise OutputPathError(path, "is a file, not a folder")
    home = _first_existing(path if folder else path.parent)
    if not home.is_dir():
        raise OutputPathError(path, f"{home} is a file, not a folder")
    want = path.absolute() if folder else path.parent.absolute()
    if not create and home.absolute() != want:
        raise OutputPathError(path, f"folder {path.parent} does not exist")
    if not os.access(home, os.W_OK | os.X_OK):
        raise OutputPathError(path, f"folder {home} is not writable")
    return path


@contextmanager
def _temp_beside(path: Path, mode: str) -> Iterator[tuple[IO[Any], str]]:
    """A temporary file in ``path``'s folder, synced when the block ends
    and deleted if it raises."""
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
            yield fh, tmp
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _replace(tmp: str, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
    with _temp_beside(path, mode) as (fh, tmp):
        yield fh
    _replace(tmp, path)


@dataclass(frozen=True)
class _Stream:
    """A 1-D array written chunk by chunk, never whole in memory."""

    dtype: np.dtype
    length: int
    chunks: Callable[[], Iterator[np.ndarray]]

    @property
    def shape(self) -> tuple[int]:
        return (self.length,)

    @property
    def nbytes(self) -> int:
        return self.length * self.dtype.itemsize


def _smallest_int(lo: int, hi: int) -> np.dtype:
    """The narrowest integer dtype holding ``[lo, hi]`` (unsigned if lo >= 0).
    """
    kinds = (np.uint8, np.uint16, np.uint32, np.uint64) if lo >= 0 else (
        np.int8, np.int16, np.int32, np.int64)
    for k in kinds:
        info = np.iinfo(k)
        if info.min <= lo and hi <= info.max:
            return np.dtype(k)
    raise ValueError(f"no integer dtype holds [{lo}, {hi}]")


def _batches(n: int, size: int) -> Iterator[tuple[int, int]]:
    for lo in range(0, n, size):
        yield lo, min(lo + size, n)


def _encode_transitions(tr: Transitions, chunk: int = _CHUNK
                        ) -> dict[str, _Stream]:
    """``window_step`` (differences of consecutive windows, the first from
    0) and ``first_offset`` (position of the first follower in its window),
    each in the narrowest integer dtype: 2-3 bytes an entry instead of 8,
    and runs that deflate well (neighbouring rows list nearly the same
    windows)."""
    win, first = tr.window, tr.first
    wptr = tr.window_ptr
    e = win.shape[0]

    def steps(lo: int, hi: int) -> np.ndarray:
        prev = int(win[lo - 1]) if lo else 0
        return np.diff(win[lo:hi].astype(np.int64), prepend=prev)

    def offsets(lo: int, hi: int) -> np.ndarray:
        w = win[lo:hi]
        return first[lo:hi].astype(np.int64) - wptr[w]

    out = {}
    for name, fn in (("transitions.window_step", steps),
                     ("transitions.first_offset", offsets)):
        lo_v, hi_v = 0, 0
        for lo, hi in _batches(e, chunk):
            x = fn(lo, hi)
            lo_v, hi_v = min(lo_v, int(x.min())), max(hi_v, int(x.max()))
        dt = _smallest_int(lo_v, hi_v)
        out[name] = _Stream(
            dt, e, lambda fn=fn, dt=dt: (fn(lo, hi).astype(dt)
                                         for lo, hi in _batches(e, chunk)))
    return out


def _chunks_of(x: np.ndarray | _Member, size: int) -> Iterator[np.ndarray]:
    """Consecutive chunks of ``size`` entries of an array or of a member
    still in its file."""
    if isinstance(x, _Member):
        yield from x.chunks(size)
        return
    for lo, hi in _batches(x.shape[0], size):
        yield x[lo:hi]


def _decode_transitions(a: dict[str, Any], wptr: np.ndarray,
                        chunk: int = _CHUNK
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`_encode_transitions`: int32 windows and firsts.
    The encoded arrays may be members still in their file
    (:class:`_Member`): then they are read chunk by chunk, and only the
    decoded arrays are ever whole in memory."""
    step = a["transitions.window_step"]
    off = a["transitions.first_offset"]
    if step.shape != off.shape:
        raise InvalidInstanceError(
            "transitions.first_offset",
            f"has {off.shape[0]} entries, window_step {step.shape[0]}")
    e = step.shape[0]
    win = np.empty(e, dtype=np.int32)
    first = np.empty(e, dtype=np.int32)
    nw = wptr.shape[0] - 1
    wptr64 = np.asarray(wptr, dtype=np.int64)
    acc = 0
    lo = 0
    for s_chunk, o_chunk in zip(_chunks_of(step, chunk),
                                _chunks_of(off, chunk), strict=True):
        hi = lo + s_chunk.shape[0]
        acc, code, bad = _decode_chunk(s_chunk, o_chunk, wptr64, acc,
                                       win[lo:hi], first[lo:hi])
        if code == 1:
            w = int(np.sum(s_chunk[:bad + 1], dtype=np.int64)) + \
                int(win[lo - 1] if lo else 0)
            raise InvalidInstanceError(
                "transitions.window_step",
                f"entry {lo + bad} decodes to window {w}, not in "
                f"0..{nw - 1}")
        if code == 2:
            raise InvalidInstanceError("transitions.first_offset",
                                       "must be >= 0")
        if code == 3:
            raise InvalidInstanceError("transitions.first_offset",
                                       "decodes beyond the collects")
        lo = hi
    win.setflags(write=False)
    first.setflags(write=False)
    return win, first


@numba.njit(cache=True, nogil=True)
def _decode_chunk(step, off, wptr, acc, win, first
                  ):  # pragma: no cover - compiled
    """Decode one chunk of entries into ``win`` and ``first`` (running
    window ``acc`` before it); returns the window after it and the first
    defect: 1, a window out of range; 2, a negative offset; 3, a follower
    past int32 (with its index in the chunk)."""
    nw = wptr.shape[0] - 1
    for i in range(step.shape[0]):
        acc += np.int64(step[i])
        if acc < 0 or acc >= nw:
            return acc, 1, i
        o = np.int64(off[i])
        if o < 0:
            return acc, 2, i
        f = wptr[acc] + o
        if f >= 2**31:
            return acc, 3, i
        win[i] = acc
        first[i] = f
    return acc, 0, -1


@dataclass(frozen=True, eq=False)
class PackedTransitions:
    """A transition structure in its file encoding: ``window_step`` and
    ``first_offset`` in their narrowest integer dtypes (2-3 bytes an entry
    where :class:`~tasking_opt.transitions.Transitions` takes 8).

    A fleet's generator keeps each satellite's structure packed until the
    fleet file is written (:func:`concatenate_packed`), so a day of
    10^9 entries never holds them decoded.

    Parameters
    ----------
    far, ptr, window_ptr
        As in :class:`~tasking_opt.transitions.Transitions`.
    window_step, first_offset
        The encoded entries (docs/instance-format.md).
    """

    far: np.ndarray
    ptr: np.ndarray
    window_step: np.ndarray
    first_offset: np.ndarray
    window_ptr: np.ndarray

    @property
    def num_collects(self) -> int:
        return int(self.far.shape[0])

    @property
    def num_entries(self) -> int:
        return int(self.window_step.shape[0])

    @property
    def nbytes(self) -> int:
        return sum(x.nbytes for x in (self.far, self.ptr, self.window_step,
                                      self.first_offset, self.window_ptr))

    def members(self) -> dict[str, np.ndarray]:
        """The four ``transitions.*`` members of an instance file."""
        return {"transitions.far": self.far, "transitions.ptr": self.ptr,
                "transitions.window_step": self.window_step,
                "transitions.first_offset": self.first_offset}

    def unpack(self) -> Transitions:
        """The decoded structure.

        Examples
        --------
        >>> from tasking_opt.engine.synthetic import random_instance
        >>> tr = random_instance(20, seed=1)[0].transitions
        >>> back = pack_transitions(tr).unpack()
        >>> bool((back.window == tr.window).all())
        True
        """
        win, first = _decode_transitions(self.members(), self.window_ptr)
        return Transitions(far=self.far, ptr=self.ptr, window=win,
                           first=first, window_ptr=self.window_ptr)


def pack_transitions(tr: Transitions) -> PackedTransitions:
    """The file encoding of ``tr``, in memory (see
    :class:`PackedTransitions`)."""
    enc = _encode_transitions(tr)
    return PackedTransitions(
        tr.far, tr.ptr, _whole(enc["transitions.window_step"]),
        _whole(enc["transitions.first_offset"]), tr.window_ptr)


def concatenate_packed(parts: Sequence[PackedTransitions]
                       ) -> PackedTransitions:
    """:func:`tasking_opt.transitions.concatenate` of packed structures,
    without decoding them: the same structure, packed exactly as
    :func:`write` packs it (so the file has the same bytes).

    Examples
    --------
    >>> from tasking_opt.transitions import concatenate
    >>> from tasking_opt.engine.synthetic import random_instance
    >>> a = random_instance(20, seed=1)[0].transitions
    >>> b = random_instance(30, seed=2)[0].transitions
    >>> both = concatenate_packed([pack_transitions(a), pack_transitions(b)])
    >>> ref = pack_transitions(concatenate([a, b]))
    >>> all((x == y).all() and x.dtype == y.dtype for x, y in
    ...     zip(both.members().values(), ref.members().values()))
    True
    """
    members, wptr = _packed_members(parts)
    step = members["transitions.window_step"]
    off = members["transitions.first_offset"]
    assert isinstance(step, _Stream) and isinstance(off, _Stream)
    return PackedTransitions(members["transitions.far"],  # type: ignore[arg-type]
                             members["transitions.ptr"],  # type: ignore[arg-type]
                             _whole(step), _whole(off), wptr)


def _whole(col: _Stream) -> np.ndarray:
    """The array a stream writes, in memory (frozen)."""
    out = np.empty(col.length, dtype=col.dtype)
    lo = 0
    for part in col.chunks():
        out[lo:lo + part.shape[0]] = part
        lo += part.shape[0]
    out.setflags(write=False)
    return out


def _packed_members(parts: Sequence[PackedTransitions]
                    ) -> tuple[dict[str, np.ndarray | _Stream], np.ndarray]:
    """The ``transitions.*`` members of the concatenation of packed
    structures (the encoded entries as streams over the parts, so that no
    concatenated copy is ever made) and its window pointers."""
    if not parts:
        raise ValueError("concatenate_packed needs at least one structure")
    n = np.cumsum([0] + [p.num_collects for p in parts])
    nw = np.cumsum([0] + [p.window_ptr.shape[0] - 1 for p in parts])
    e = np.cumsum([0] + [p.num_entries for p in parts])
    # Window steps are differences of consecutive entries' windows: inside
    # a part they do not change; the first entry of a part steps from the
    # last window of the entries before it (from 0 before the first entry).
    first_step: list[int] = []
    last = 0
    for i, p in enumerate(parts):
        if p.num_entries:
            first_step.append(int(nw[i]) + int(p.window_step[0]) - last)
            last = int(nw[i]) + int(np.sum(p.window_step, dtype=np.int64))
        else:
            first_step.append(0)
    full = [p for p in parts if p.num_entries]
    steps = [int(p.window_step.min()) for p in full] + \
        [int(p.window_step.max()) for p in full] + first_step
    step_dt = _smallest_int(min([0, *steps]), max([0, *steps]))
    off_dt = _smallest_int(0, max([0] + [int(p.first_offset.max())
                                         for p in full]))

    def step_chunks() -> Iterator[np.ndarray]:
        for i, p in enumerate(parts):
            for lo, hi in _batches(p.num_entries, _CHUNK):
                x = p.window_step[lo:hi].astype(step_dt)
                if lo == 0:
                    x[0] = first_step[i]
                yield x

    def offset_chunks() -> Iterator[np.ndarray]:
        for p in parts:
            for lo, hi in _batches(p.num_entries, _CHUNK):
                yield p.first_offset[lo:hi].astype(off_dt)

    def shifted(get: Callable[[PackedTransitions], np.ndarray],
                dtype: Any, shift: np.ndarray) -> np.ndarray:
        out = np.concatenate([np.asarray(get(p), dtype=np.int64) + shift[i]
                              for i, p in enumerate(parts)]).astype(dtype)
        out.setflags(write=False)
        return out

    ptr = np.append(shifted(lambda p: p.ptr[:-1], np.int64, e), e[-1])
    wptr = np.append(shifted(lambda p: p.window_ptr[:-1], np.int64, n), n[-1])
    for arr in (ptr, wptr):
        arr.setflags(write=False)
    members: dict[str, np.ndarray | _Stream] = {
        "transitions.far": shifted(lambda p: p.far, np.int32, n),
        "transitions.ptr": ptr,
        "transitions.window_step": _Stream(step_dt, int(e[-1]), step_chunks),
        "transitions.first_offset": _Stream(off_dt, int(e[-1]),
                                            offset_chunks),
    }
    return members, wptr


def _write_container(
    path: str | Path, header: dict[str, Any],
    arrays: dict[str, np.ndarray | _Stream],
) -> None:
    with atomic_write(path) as fh:
        _dump_container(fh, header, arrays)


def _dump_container(
    fh: IO[bytes], header: dict[str, Any],
    arrays: dict[str, np.ndarray | _Stream],
) -> None:
    header = dict(header)
    header["arrays"] = {
        k: {"dtype": v.dtype.str, "shape": list(v.shape)}
        for k, v in arrays.items()
    }
    text = json.dumps(header, indent=1, sort_keys=True, allow_nan=False)
    with zipfile.ZipFile(fh, "w", zipfile.ZIP_STORED) as zf:
        info = zipfile.ZipInfo("header.json", _ZIP_DATE)
        zf.writestr(info, text.encode())
        for name, arr in arrays.items():
            # streamed: no in-memory copy of a (possibly GB-sized) array
            if not isinstance(arr, _Stream):
                arr = np.ascontiguousarray(arr)
            big = arr.nbytes + 4096 > zipfile.ZIP64_LIMIT
            info = zipfile.ZipInfo(f"{name}.npy", _ZIP_DATE)
            if arr.nbytes > DEFLATE_MIN_BYTES:
                info.compress_type = zipfile.ZIP_DEFLATED
                # level 1: most of the gain at a fraction of the time
                # (Python 3.13 renamed the attribute)
                for attr in ("compress_level", "_compresslevel"):
                    try:
                        setattr(info, attr, 1)
                        break
                    except AttributeError:
                        continue
            with zf.open(info, "w", force_zip64=big) as out:
                if isinstance(arr, _Stream):
                    np.lib.format.write_array_header_1_0(out, {
                        "descr": np.lib.format.dtype_to_descr(arr.dtype),
                        "fortran_order": False, "shape": arr.shape})
                    for chunk in arr.chunks():
                        out.write(chunk.tobytes())
                else:
                    np.lib.format.write_array(out, arr, allow_pickle=False)


#: Members that readers of an instance decode chunk by chunk straight from
#: the file when they are large (:class:`_Member`).
_STREAMED_MEMBERS = frozenset({"transitions.window_step",
                               "transitions.first_offset"})


@dataclass(frozen=True)
class _Member:
    """A 1-D ``.npy`` member left in its file, read chunk by chunk: the
    encoded transitions of a fleet day are gigabytes, and reading them
    whole next to their decoded arrays would need both at once."""

    path: Path
    name: str
    dtype: np.dtype
    shape: tuple[int, ...]

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def chunks(self, size: int) -> Iterator[np.ndarray]:
        item = self.dtype.itemsize
        try:
            with zipfile.ZipFile(self.path) as zf, zf.open(self.name) as fh:
                _npy_header(fh)
                left = self.shape[0]
                while left:
                    k = min(size, left)
                    buf = fh.read(k * item)
                    if len(buf) != k * item:
                        raise ValueError("the member ends early")
                    yield np.frombuffer(buf, dtype=self.dtype)
                    left -= k
        except (ValueError, OSError, zipfile.BadZipFile, zlib.error) as exc:
            raise InvalidFileError(self.name[:-4],
                                   f"unreadable array ({exc})",
                                   self.path) from None


def _npy_header(fh: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    """``(shape, fortran_order, dtype)`` of the ``.npy`` stream at ``fh``,
    which is left at the start of the data."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh)
    return np.lib.format.read_array_header_2_0(fh)


def _lazy_member(zf: zipfile.ZipFile, path: Path, member: str
                 ) -> _Member | None:
    """The member as a :class:`_Member` if it is a large plain 1-D array,
    else None (read it whole, and let the usual checks judge it)."""
    with zf.open(member) as fh:
        shape, fortran, dtype = _npy_header(fh)
    big = len(shape) == 1 and shape[0] * dtype.itemsize > DEFLATE_MIN_BYTES
    if fortran or dtype.hasobject or not big:
        return None
    return _Member(path, member, dtype, tuple(shape))


def load_dict(path: str | Path, *, streamed: Iterable[str] = ()
              ) -> dict[str, Any]:
    """Parse a container file into ``{"header": dict, "arrays": dict}``.

    No domain checks happen here beyond the container itself.

    Parameters
    ----------
    path
        The file.
    streamed
        Array names that, when larger than 64 MiB, are left in the file
        and read chunk by chunk by whoever uses them (an object with the
        array's ``dtype``, ``shape`` and ``chunks(size)``).

    Raises
    ------
    InvalidFileError
        If the file is missing, not a zip/npz container, or lacks a
        readable ``header.json``.
    """
    path = Path(path)
    streamed = frozenset(streamed)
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
        arrays: dict[str, Any] = {}
        for member in sorted(names - {"header.json"}):
            if not member.endswith(".npy"):
                raise InvalidFileError(member, "unexpected member", path)
            try:
                lazy = _lazy_member(zf, path, member) \
                    if member[:-4] in streamed else None
                if lazy is not None:
                    arrays[member[:-4]] = lazy
                    continue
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
def _check_format(
    header: dict[str, Any], expected: str,
    error: type[InvalidInstanceError] = InvalidFileError,
) -> None:
    """The header names format ``expected`` in a version this package
    reads; else ``error`` naming the field."""
    fmt = header.get("format")
    if fmt != expected:
        raise error("format", f"expected {expected!r}, found {fmt!r}")
    ver = header.get("format_version")
    if ver not in READABLE_VERSIONS or isinstance(ver, bool):
        raise error(
            "format_version",
            f"version {ver!r} is not supported (this package reads "
            f"versions {', '.join(map(str, READABLE_VERSIONS))})",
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
    # in memory an instance is always of the current version
    return Metadata(**meta)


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


def _satellites_from(header: dict[str, Any], version: int) -> Satellites:
    """The satellites table of a v3 header; one satellite made from the
    ``agility`` section of v1 and v2 headers."""
    if version < 3:
        agility = header.get("agility")
        if not isinstance(agility, dict):
            raise InvalidInstanceError("agility", "missing or not an object")
        return Satellites.single(SlewModel(
            rate=_number(agility, "slew_rate", "agility"),
            settle=_number(agility, "settle_time", "agility"),
        ))
    table = header.get("satellites")
    if not isinstance(table, dict):
        raise InvalidInstanceError("satellites", "missing or not an object")
    # v4 adds the resource settings (read with the onboard resources)
    known = SATELLITE_FIELDS + (("resources",) if version >= 4 else ())
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise InvalidInstanceError(f"satellites.{unknown[0]}",
                                   "unknown field")
    for key in SATELLITE_FIELDS:
        if not isinstance(table.get(key), list):
            raise InvalidInstanceError(f"satellites.{key}",
                                       "missing or not a list")
    for key in ("slew_rate", "settle_time"):
        if not all(isinstance(v, int | float) and not isinstance(v, bool)
                   for v in table[key]):
            raise InvalidInstanceError(f"satellites.{key}",
                                       "must be a list of numbers")
    return Satellites(tuple(table["name"]), table["slew_rate"],
                      table["settle_time"], tuple(table["orbit_source"]))


def _check_collect_satellite(arrays: dict[str, np.ndarray]) -> None:
    """``collects.satellite`` (stored for readers in other languages) is
    the satellite of each collect's window."""
    cs, cw = arrays["collects.satellite"], arrays["collects.window"]
    ws = arrays["windows.satellite"]
    if cs.shape != cw.shape:
        raise InvalidInstanceError(
            "collects.satellite",
            f"must have one row per collect ({cw.shape[0]}), got "
            f"{cs.shape[0]}")
    # the window indices are checked against the windows before this
    wrong = cs != ws[cw]
    if wrong.any():
        i = int(np.flatnonzero(wrong)[0])
        raise InvalidInstanceError(
            "collects.satellite",
            f"collect {i} is on satellite {int(cs[i])} but its window "
            f"{int(cw[i])} is on satellite {int(ws[cw[i]])}")


def _refuse_onboard_fields(header: dict[str, Any], arrays: dict[str, Any],
                           version: int) -> None:
    """A file older than version 4 holds none of the onboard resources'
    fields: say so by name, rather than call them unknown."""
    if version >= ONBOARD_FORMAT_VERSION:
        return
    found = sorted(set(arrays) & set(ONBOARD_ARRAYS))
    sats = header.get("satellites")
    if isinstance(sats, dict) and "resources" in sats:
        found.append("satellites.resources")
    if "stations" in header:
        found.append("stations")
    if found:
        raise InvalidInstanceError(
            found[0], f"is a version-{ONBOARD_FORMAT_VERSION} field "
            f"(onboard resources), but the file says format_version "
            f"{version}")


def _number_list(section: dict[str, Any], key: str, where: str) -> list:
    """``section[key]``, a list of numbers (JSON; bools are not numbers)."""
    val = section.get(key)
    if not isinstance(val, list):
        raise InvalidInstanceError(f"{where}.{key}", "missing or not a list")
    if not all(isinstance(v, int | float) and not isinstance(v, bool)
               for v in val):
        raise InvalidInstanceError(f"{where}.{key}",
                                   "must be a list of numbers")
    return val


def _stations_from(header: dict[str, Any]) -> Stations:
    """The stations table of a version-4 header."""
    table = header.get("stations")
    if not isinstance(table, dict):
        raise InvalidInstanceError("stations", "missing or not an object")
    unknown = sorted(set(table) - set(STATION_FIELDS))
    if unknown:
        raise InvalidInstanceError(f"stations.{unknown[0]}", "unknown field")
    names = table.get("name")
    if not isinstance(names, list):
        raise InvalidInstanceError("stations.name", "missing or not a list")
    lat, lon, height, mask = (np.asarray(_number_list(table, key,
                                                      "stations"),
                                         dtype=np.float64)
                              for key in STATION_FIELDS[1:])
    return Stations(tuple(names), lat, lon, height, mask)


def _resources_from(header: dict[str, Any]) -> tuple[Resources, ...]:
    """The ``resources`` list of a version-4 satellites table: one object
    per satellite holding the settings that differ from the defaults."""
    entries = header["satellites"].get("resources")
    if not isinstance(entries, list):
        raise InvalidInstanceError(
            "satellites.resources", "missing or not a list (one object of "
            "resource settings per satellite)")
    return tuple(Resources.from_dict(d, f"satellites.resources[{s}]")
                 for s, d in enumerate(entries))


def _onboard_from(header: dict[str, Any], a: dict[str, Any]) -> Onboard:
    """The onboard resources of a version-4 instance (its arrays already
    checked for presence, kind and dimensions)."""
    resources = _resources_from(header)
    stations = _stations_from(header)
    downlinks = Downlinks(
        a["downlinks.satellite"], a["downlinks.station"],
        a["downlinks.start"], a["downlinks.end"],
        a["downlinks.los_start"], a["downlinks.los_end"])
    eclipses = Eclipses(a["eclipses.satellite"], a["eclipses.start"],
                        a["eclipses.end"])
    return Onboard(resources, stations, downlinks, a["downlinks.feasible"],
                   eclipses)


def _onboard_to(onboard: Onboard) -> tuple[dict[str, Any], dict[str, Any]]:
    """The header's stations table, the satellites' ``resources`` list and
    the version-4 arrays of an instance's onboard resources."""
    st, d, e = onboard.stations, onboard.downlinks, onboard.eclipses
    stations = {"name": list(st.name),
                **{key: getattr(st, key).tolist()
                   for key in STATION_FIELDS[1:]}}
    # floats, so the same settings give the same bytes however they
    # were typed (8e9 or 8_000_000_000)
    resources = [{k: float(v) for k, v in r.to_dict().items()}
                 for r in onboard.resources]
    arrays = {
        "downlinks.satellite": d.satellite, "downlinks.station": d.station,
        "downlinks.start": d.start, "downlinks.end": d.end,
        "downlinks.los_start": d.los_start, "downlinks.los_end": d.los_end,
        "downlinks.feasible": onboard.feasible,
        "eclipses.satellite": e.satellite, "eclipses.start": e.start,
        "eclipses.end": e.end,
    }
    return {"stations": stations, "resources": resources}, arrays


def instance_from_dict(data: dict[str, Any]) -> Instance:
    """Build a checked :class:`Instance` from :func:`load_dict` output."""
    header, arrays = data["header"], data["arrays"]
    _check_format(header, INSTANCE_FORMAT)
    version = header["format_version"]
    _refuse_onboard_fields(header, arrays, version)
    spec = _ARRAYS_OF_VERSION[version]
    if version >= 3 and set(EPHEMERIS_ARRAYS) & set(arrays):
        spec = {**spec, **EPHEMERIS_ARRAYS}
    _check_arrays(arrays, spec)
    meta = _meta_from(header)
    ids = header.get("targets", {}).get("id")
    if not isinstance(ids, list):
        raise InvalidInstanceError("targets.id", "missing list of ids")
    sats = _satellites_from(header, version)
    a = arrays
    targets = Targets(
        ids, a["targets.lat"], a["targets.lon"], a["targets.alt"],
        a["targets.reward"],
    )
    windows = Windows(a["windows.target"], a["windows.start"],
                      a["windows.end"], a.get("windows.satellite"))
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
    if version >= 3:
        _check_collect_satellite({**a, "windows.satellite":
                                  windows.satellite})
    wptr = window_ptr(collects.window, len(windows))
    if version == 1:
        win, first = a["transitions.window"], a["transitions.first"]
    else:
        win, first = _decode_transitions(a, wptr)
    trans = Transitions(
        far=a["transitions.far"],
        ptr=a["transitions.ptr"],
        window=win,
        first=first,
        window_ptr=wptr,
    )
    eph = (Ephemeris(a["ephemeris.satellite"], a["ephemeris.t"],
                     a["ephemeris.position"], a["ephemeris.velocity"])
           if "ephemeris.t" in a else None)
    onboard = (_onboard_from(header, a)
               if version >= ONBOARD_FORMAT_VERSION else None)
    return Instance(
        targets, windows, collects, sats.envelope(), trans,
        a["scenarios.feasible"], meta, sats, eph, onboard,
    )


def instance_to_dict(
    inst: Instance,
    packed: PackedTransitions | Sequence[PackedTransitions] | None = None,
) -> dict[str, Any]:
    """The header and arrays that :func:`write` stores for an instance.

    Parameters
    ----------
    inst
        The instance.
    packed
        Its transition structure, packed (or the satellites' structures,
        stored as their concatenation without making it in memory), to
        store instead of ``inst.transitions``: a fleet's writer keeps the
        structures packed and builds the instance with the empty relation.
    """
    t, w, c, tr = inst.targets, inst.windows, inst.collects, inst.transitions
    sats = inst.satellites
    assert sats is not None  # set by Instance.__post_init__
    # version 4 only with onboard resources: every other instance keeps
    # the version 3 bytes it always had
    header: dict[str, Any] = {
        "format": INSTANCE_FORMAT,
        "format_version": FORMAT_VERSION if inst.onboard is None
        else ONBOARD_FORMAT_VERSION,
        "writer": {"package": "tasking_opt", "version": __version__},
        "meta": _meta_to(inst.meta),
        "targets": {"id": list(t.id)},
        "satellites": {
            "name": list(sats.name),
            "slew_rate": sats.slew_rate.tolist(),
            "settle_time": sats.settle_time.tolist(),
            "orbit_source": list(sats.orbit_source),
        },
        "frames": {"los": "GCRF", "time": "s since meta.epoch (UTC)"},
    }
    arrays = {
        "targets.lat": t.lat, "targets.lon": t.lon, "targets.alt": t.alt,
        "targets.reward": t.reward,
        "windows.satellite": w.satellite,
        "windows.target": w.target, "windows.start": w.start,
        "windows.end": w.end,
        "collects.satellite": inst.collect_satellite,
        "collects.target": c.target, "collects.window": c.window,
        "collects.start": c.start, "collects.end": c.end,
        "collects.los_start": c.los_start, "collects.los_end": c.los_end,
        **_transition_members(tr, packed),
        "scenarios.feasible": inst.feasible,
    }
    if inst.ephemeris is not None:
        e = inst.ephemeris
        arrays.update({"ephemeris.satellite": e.satellite, "ephemeris.t": e.t,
                       "ephemeris.position": e.position,
                       "ephemeris.velocity": e.velocity})
    if inst.onboard is not None:
        tables, onboard_arrays = _onboard_to(inst.onboard)
        header["stations"] = tables["stations"]
        header["satellites"]["resources"] = tables["resources"]
        arrays.update(onboard_arrays)
    return {"header": header, "arrays": arrays}


def _transition_members(
    tr: Transitions,
    packed: PackedTransitions | Sequence[PackedTransitions] | None,
) -> dict[str, np.ndarray | _Stream]:
    if packed is None:
        return {"transitions.far": tr.far, "transitions.ptr": tr.ptr,
                **_encode_transitions(tr)}
    if isinstance(packed, PackedTransitions):
        return dict(packed.members())
    return _packed_members(packed)[0]


def evaluation_from_dict(data: dict[str, Any]) -> EvaluationSet:
    """Build a checked :class:`EvaluationSet` from :func:`load_dict` output."""
    header, arrays = data["header"], data["arrays"]
    _check_format(header, EVALUATION_FORMAT)
    version = header["format_version"]
    _refuse_onboard_fields({}, arrays, version)
    onboard = version >= ONBOARD_FORMAT_VERSION
    _check_arrays(arrays, _ONBOARD_EVALUATION_ARRAYS if onboard
                  else EVALUATION_ARRAYS)
    return EvaluationSet(
        instance_fingerprint=header.get("instance_fingerprint"),  # type: ignore[arg-type]
        feasible=arrays["scenarios.feasible"],
        meta=_meta_from(header),
        downlink_feasible=arrays["downlinks.feasible"] if onboard else None,
    )


def evaluation_to_dict(ev: EvaluationSet) -> dict[str, Any]:
    """The header and arrays that :func:`write` stores for an evaluation
    set: version 4 with ``downlinks.feasible`` for an instance with
    onboard resources, else version 3 as before resources existed."""
    onboard = ev.downlink_feasible is not None
    header = {
        "format": EVALUATION_FORMAT,
        "format_version": ONBOARD_FORMAT_VERSION if onboard
        else FORMAT_VERSION,
        "writer": {"package": "tasking_opt", "version": __version__},
        "meta": _meta_to(ev.meta),
        "instance_fingerprint": ev.instance_fingerprint,
    }
    arrays = {"scenarios.feasible": ev.feasible}
    if onboard:
        arrays["downlinks.feasible"] = ev.downlink_feasible  # type: ignore[assignment]
    return {"header": header, "arrays": arrays}


#: A plan of one unnamed sequence is written in its version-2 form (the
#: bytes it always had); a fleet plan, one sequence per satellite, is v3.
_FLAT_PLAN_VERSION = 2


def _indices(value: Any, field: str) -> np.ndarray:
    if not isinstance(value, list) or not all(
        isinstance(i, int) and not isinstance(i, bool) for i in value
    ):
        raise InvalidPlanError(field, "must be a list of integers")
    return np.asarray(value, dtype=np.int64)


def _plan_sequences(data: dict[str, Any]) -> dict[str, Any]:
    """The collects of a plan file: ``collects`` (one sequence) or, from
    version 3, ``sequences`` (satellite name -> collects)."""
    has_flat, has_seq = "collects" in data, "sequences" in data
    if has_flat and has_seq:
        raise InvalidPlanError(
            "sequences", "a plan holds collects or sequences, not both")
    if not has_seq:
        return {"collects": _indices(data.get("collects"), "collects")}
    if data["format_version"] < 3:
        raise InvalidPlanError(
            "sequences", "needs format_version 3 (fleet plans)")
    seqs = data["sequences"]
    if not isinstance(seqs, dict) or not seqs:
        raise InvalidPlanError(
            "sequences", "must be an object: satellite name -> collects")
    got = {name: _indices(v, f"sequences.{name}")
           for name, v in seqs.items()}
    flat = np.concatenate([np.zeros(0, np.int64), *got.values()])
    return {"collects": flat, "satellites": tuple(got),
            "sequence_lengths": tuple(v.size for v in got.values())}


def plan_from_dict(data: Any) -> Plan:
    """Build a :class:`Plan` from parsed plan JSON."""
    if not isinstance(data, dict):
        raise InvalidPlanError("plan", "must be a JSON object")
    _check_format(data, PLAN_FORMAT, InvalidPlanError)
    parts = _plan_sequences(data)
    settings = data.get("settings", {})
    if not isinstance(settings, dict):
        raise InvalidPlanError("settings", "must be an object")
    fp = data.get("instance_fingerprint")
    if fp is not None and not isinstance(fp, str):
        raise InvalidPlanError("instance_fingerprint", "must be a string")
    # plans written before backup collects existed allow one per target
    m = data.get("max_collects_per_target", 1)
    if isinstance(m, bool) or not isinstance(m, int) or m < 1:
        raise InvalidPlanError(
            "max_collects_per_target", f"must be an integer >= 1, got {m!r}")
    # plans of instances without onboard resources hold no downlinks
    if "downlinks" in data and data["format_version"] < ONBOARD_FORMAT_VERSION:
        raise InvalidPlanError(
            "downlinks", f"needs format_version {ONBOARD_FORMAT_VERSION} "
            "(plans with downlinks)")
    downlinks = _indices(data.get("downlinks", []), "downlinks")
    return Plan(
        solver=str(data.get("solver", "")),
        settings=settings,
        instance_fingerprint=fp,
        max_collects_per_target=m,
        downlinks=downlinks,
        **parts,
    )


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The JSON object :func:`write` stores for a plan: version 2 with
    ``collects`` for one sequence, version 3 with ``sequences`` keyed by
    satellite name for a fleet plan; version 4 (either form) for a plan
    with downlinks."""
    if plan.downlinks.size:
        version = ONBOARD_FORMAT_VERSION
    else:
        version = FORMAT_VERSION if plan.satellites else _FLAT_PLAN_VERSION
    out: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "format_version": version,
        "solver": plan.solver,
        "settings": dict(plan.settings),
        "instance_fingerprint": plan.instance_fingerprint,
    }
    # written only when it allows backups, so a one-per-target plan file
    # keeps the bytes it always had
    if plan.max_collects_per_target != 1:
        out["max_collects_per_target"] = plan.max_collects_per_target
    if plan.satellites:
        out["sequences"] = {name: [int(i) for i in seq]
                            for name, seq in plan.sequences().items()}
    else:
        out["collects"] = [int(i) for i in plan.collects]
    # only when the plan downlinks, so every other plan file keeps its bytes
    if plan.downlinks.size:
        out["downlinks"] = [int(i) for i in plan.downlinks]
    return out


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
    return _with_file(lambda: instance_from_dict(
        load_dict(path, streamed=_STREAMED_MEMBERS)), path)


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
        data = load_dict(path, streamed=_STREAMED_MEMBERS)
        if data["header"].get("format") == EVALUATION_FORMAT:
            return evaluation_from_dict(data)
        return instance_from_dict(data)

    return _with_file(parse, path)


def _dumper(obj: Instance | EvaluationSet | Plan
            ) -> tuple[str, Callable[[IO[Any]], None]]:
    """The file mode and the function that writes ``obj`` into a file."""
    if isinstance(obj, Plan):
        text = json.dumps(plan_to_dict(obj), indent=1, allow_nan=False)
        return "w", lambda fh: fh.write(text + "\n")
    if isinstance(obj, Instance):
        d = instance_to_dict(obj)
    elif isinstance(obj, EvaluationSet):
        d = evaluation_to_dict(obj)
    else:
        raise TypeError(f"cannot write {type(obj).__name__}")
    return "wb", lambda fh: _dump_container(fh, d["header"], d["arrays"])


def write(obj: Instance | EvaluationSet | Plan, path: str | Path) -> Path:
    """Write an instance, evaluation set or plan atomically.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    mode, dump = _dumper(obj)
    with atomic_write(path, mode) as fh:
        dump(fh)
    return path


def write_together(
    items: Sequence[tuple[Instance | EvaluationSet | Plan, str | Path]],
) -> list[Path]:
    """Write several files all-or-nothing, e.g. an instance and its
    evaluation set.

    Each object goes to a temporary file beside its path; only when every
    one is written are they renamed into place. If a write or a rename
    fails, the paths already renamed get their old file back (or are
    removed if they had none), so either every path holds its new file or
    every path is as it was.

    Parameters
    ----------
    items
        ``(object, path)`` pairs.

    Returns
    -------
    list of pathlib.Path
        The paths written.
    """
    return _stage_and_replace([(*_dumper(obj), path) for obj, path in items])


def write_containers_together(
    items: Sequence[tuple[dict[str, Any], str | Path]],
) -> list[Path]:
    """:func:`write_together` for containers given as the
    ``{"header": ..., "arrays": ...}`` dicts of :func:`instance_to_dict`
    and :func:`evaluation_to_dict`."""
    def dumper(d: dict[str, Any]) -> Callable[[IO[Any]], None]:
        return lambda fh: _dump_container(fh, d["header"], d["arrays"])

    return _stage_and_replace([("wb", dumper(d), path) for d, path in items])


def _stage_and_replace(
    items: Sequence[tuple[str, Callable[[IO[Any]], None], str | Path]],
) -> list[Path]:
    """Dump each item to a temporary file beside its path, then rename
    them all into place, or none (:func:`write_together`)."""
    staged: list[tuple[str, Path]] = []
    try:
        for mode, dump, path in items:
            path = Path(path)
            with _temp_beside(path, mode) as (fh, tmp):
                dump(fh)
            staged.append((tmp, path))
        _replace_all(staged)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return [p for _, p in staged]


def _set_aside(path: Path) -> str | None:
    """A hard link to ``path``'s current file, to restore it from; None if
    there is no file. Without hard links the file is moved aside."""
    if not path.is_file():
        return None
    fd, old = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=".old")
    os.close(fd)
    os.unlink(old)
    try:
        os.link(path, old)
    except OSError:
        os.replace(path, old)
    return old


def _replace_all(staged: Sequence[tuple[str, Path]]) -> None:
    """Rename every temporary file over its path, or none of them."""
    done: list[tuple[Path, str | None]] = []
    try:
        for tmp, path in staged:
            old = _set_aside(path)
            try:
                os.replace(tmp, path)
            except BaseException:
                if old is not None:
                    os.replace(old, path)
                raise
            done.append((path, old))
    except BaseException:
        for path, old in reversed(done):
            if old is None:
                path.unlink(missing_ok=True)
            else:
                os.replace(old, path)
        raise
    for _, old in done:
        if old is not None and os.path.exists(old):
            os.unlink(old)
