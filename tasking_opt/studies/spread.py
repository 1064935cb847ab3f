"""How orbit uncertainty moves imaging windows: the paper's Figures 1 and 2.

For each position-uncertainty case, sampled trajectories are drawn around
the nominal orbit and every target's windows are found in each. Each
nominal window is matched, in every sampled trajectory, to the window of
the same target whose start is nearest (within ``max_shift``); the sd of
the matched start times across the samples is that window's *start-time
spread*. Binned by the nominal start time it gives Figure 1 (spread vs
hours since epoch); divided by the mean nominal window duration it gives
Figure 2.

Windows clipped by the grid bounds are left out (their start is not an
edge), and so are nominal windows missing from some sample (a grazing pass
that a sample misses has no start time there); the share left out is
reported per case.

A scenario's ``[spread]`` settings choose how a start is read and which
statistic a bin reports: :func:`grid_starts` reads starts on a fixed time
grid, and :func:`pooled_spread` is the statistic of the paper's own code
(every sample window's start difference in the bin, pooled), instead of
the mean of the per-window sds (:func:`binned_spread`).
"""

from __future__ import annotations

import csv
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..engine.access import WindowSet, find_windows
from ..engine.scenario import Scenario, SpreadSettings, load_scenario
from ..instance import Targets
from ..io import atomic_write
from .paper import FIGURE1_SD_24H, FIGURE2_RATIO_24H

__all__ = [
    "PAPER_FIGURE1_24H",
    "CaseSpread",
    "StartSpread",
    "binned_spread",
    "case_binned",
    "case_sigma",
    "grid_starts",
    "match_start_times",
    "pooled_spread",
    "rms_log_error",
    "spread_study",
    "start_spread",
    "write_study",
]

log = logging.getLogger("tasking_opt")

#: Largest start-time shift accepted as "the same pass", s. Passes of one
#: target are at least ~80 min apart in LEO; the 24 h shift at 5 km is
#: ~1-2 min.
MAX_SHIFT = 600.0

#: The paper's Figure 1 at 24 h (its 23-24 h bin), s, by position sigma, m:
#: the plotted values in the authors' repository (sisl/SatelliteTasking.jl,
#: notebooks/IJCAI/ijcai_figures/window_difference.tex), which the
#: read-offs in docs/targets-and-access.md round.
PAPER_FIGURE1_24H: dict[int, float] = {
    1: 0.0681, 10: 0.568, 100: 2.787, 1000: 21.90, 2500: 33.76, 5000: 76.04,
}


@dataclass(frozen=True, eq=False)
class StartSpread:
    """Start-time spread of each nominal window.

    Parameters
    ----------
    target, start, duration
        ``(n,)`` the nominal windows (target, start s since epoch, length s).
    sd
        ``(n,)`` sd (ddof = 1) of the matched start times across the
        samples, s; NaN where fewer than two samples matched.
    matched
        ``(n,)`` number of samples holding a matching window.
    num_samples
        Number of sampled trajectories.
    """

    target: NDArray[np.int32]
    start: NDArray[np.float64]
    duration: NDArray[np.float64]
    sd: NDArray[np.float64]
    matched: NDArray[np.int64]
    num_samples: int

    def __len__(self) -> int:
        return int(self.target.shape[0])

    @property
    def complete(self) -> NDArray[np.bool_]:
        """Windows matched in every sample."""
        return self.matched == self.num_samples


def match_start_times(
    nominal: WindowSet,
    samples: Sequence[WindowSet],
    *,
    max_shift: float = MAX_SHIFT,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Start of the matching window of each nominal window in each sample.

    Parameters
    ----------
    nominal
        Windows of the nominal trajectory.
    samples
        Windows of each sampled trajectory.
    max_shift
        Largest accepted start-time difference, s.

    Returns
    -------
    start, found
        ``(n, S)``: the matched start (NaN if none) and whether the sample
        has a match, which is the same-target window with the nearest
        start within ``max_shift`` whose start is a true edge (not
        clipped).

    Examples
    --------
    >>> import numpy as np
    >>> from tasking_opt.engine.access import WindowSet
    >>> def ws(tg, st):
    ...     tg, st = np.array(tg, np.int32), np.array(st, float)
    ...     f = np.zeros(tg.size, bool)
    ...     return WindowSet(tg, st, st + 100.0, f, f)
    >>> nom = ws([0, 1], [1000.0, 5000.0])
    >>> start, found = match_start_times(nom, [ws([1, 0], [5003.0, 998.0])])
    >>> start[:, 0].tolist(), found[:, 0].tolist()
    ([998.0, 5003.0], [True, True])
    """
    n = len(nominal)
    out = np.full((n, len(samples)), np.nan)
    if n == 0:
        return out, np.zeros(out.shape, bool)
    for s, ws in enumerate(samples):
        ok = ~ws.clipped_start
        tg, st = ws.target[ok].astype(np.int64), ws.start[ok]
        if tg.size == 0:
            continue
        # order by (target, start) and search the nominal starts in it
        span = 2.0 * max(float(np.abs(st).max()), float(
            np.abs(nominal.start).max())) + 2.0 * max_shift + 1.0
        key = tg * span + st
        order = np.argsort(key)
        key, tg, st = key[order], tg[order], st[order]
        qt = nominal.target.astype(np.int64)
        q = qt * span + nominal.start
        hi = np.searchsorted(key, q)
        best = np.full(n, np.inf)
        pick = np.full(n, np.nan)
        for cand in (hi - 1, hi):
            c = np.clip(cand, 0, key.size - 1)
            valid = (cand >= 0) & (cand < key.size) & (tg[c] == qt)
            d = np.where(valid, np.abs(st[c] - nominal.start), np.inf)
            better = d < best
            best = np.where(better, d, best)
            pick = np.where(better, st[c], pick)
        out[:, s] = np.where(best <= max_shift, pick, np.nan)
    return out, ~np.isnan(out)


def start_spread(
    nominal: WindowSet,
    samples: Sequence[WindowSet],
    *,
    max_shift: float = MAX_SHIFT,
) -> StartSpread:
    """:class:`StartSpread` of the nominal windows (clipped ones dropped)."""
    keep = ~nominal.clipped_start & ~nominal.clipped_end
    nom = WindowSet(
        nominal.target[keep],
        nominal.start[keep],
        nominal.end[keep],
        nominal.clipped_start[keep],
        nominal.clipped_end[keep],
    )
    start, found = match_start_times(nom, samples, max_shift=max_shift)
    matched = found.sum(axis=1)
    x = np.where(found, start, 0.0)
    mean = x.sum(axis=1) / np.maximum(matched, 1)
    ss = np.where(found, (start - mean[:, None]) ** 2, 0.0).sum(axis=1)
    sd = np.full(matched.shape, np.nan)
    two = matched >= 2
    sd[two] = np.sqrt(ss[two] / (matched[two] - 1))
    return StartSpread(
        nom.target, nom.start, nom.end - nom.start, sd, matched, len(samples)
    )


def grid_starts(windows: WindowSet, step: float) -> WindowSet:
    """The windows with each start read on a time grid of ``step``.

    A start becomes the first grid epoch (a multiple of ``step`` s since
    the epoch) at or after it: where a visibility test run only at the grid
    epochs sees the window open. ``step = 0`` returns the windows as they
    are.

    Examples
    --------
    >>> import numpy as np
    >>> from tasking_opt.engine.access import WindowSet
    >>> f = np.zeros(2, bool)
    >>> ws = WindowSet(np.array([0, 1], np.int32), np.array([10.2, 11.0]),
    ...                np.array([90.0, 99.0]), f, f)
    >>> grid_starts(ws, 1.0).start.tolist()
    [11.0, 11.0]
    """
    if step < 0 or not math.isfinite(step):
        raise ValueError(f"grid step must be >= 0, got {step}")
    if step == 0:
        return windows
    # the tolerance keeps a start that is already on the grid (to rounding)
    # where it is instead of moving it a whole step
    start = np.ceil(windows.start / step - 1e-9) * step
    return WindowSet(windows.target, start, np.maximum(windows.end, start),
                     windows.clipped_start, windows.clipped_end)


def pooled_spread(
    nominal: WindowSet,
    samples: Sequence[WindowSet],
    horizon: float,
    bin_hours: float = 1.0,
    *,
    max_shift: float = MAX_SHIFT,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Pooled sd of the start differences per time bin (the authors' code).

    Every sample window whose start is a true edge is matched to the
    nominal window of the same target whose mid-time is nearest, within
    ``max_shift``; its start difference (sample minus nominal) goes to the
    bin of the sample window's start. A bin's value is the sd (ddof 1) of
    all its differences, across windows and samples together, so a window
    whose start moves much weighs as its squared shift, and the windows'
    mean shifts count as spread.

    Parameters
    ----------
    nominal, samples
        Windows of the nominal and of each sampled trajectory.
    horizon
        End of the time span, s.
    bin_hours
        Bin width, h.
    max_shift
        Largest accepted mid-time difference, s.

    Returns
    -------
    hours, sd, count
        ``(B,)`` bin centres (h since epoch), the pooled sd (NaN with fewer
        than two differences) and the number of differences.
    """
    edges = _bin_edges(horizon, bin_hours)
    nb = edges.size - 1
    count = np.zeros(nb, np.int64)
    total = np.zeros(nb)
    total2 = np.zeros(nb)
    ok_n = ~nominal.clipped_start
    nt = nominal.target[ok_n].astype(np.int64)
    nmid = 0.5 * (nominal.start[ok_n] + nominal.end[ok_n])
    nstart = nominal.start[ok_n]
    if nt.size:
        span = 2.0 * (float(np.abs(nominal.end).max()) + max_shift) + 1.0
        key = nt * span + nmid
        order = np.argsort(key)
        key, nt, nmid, nstart = key[order], nt[order], nmid[order], \
            nstart[order]
    for ws in samples:
        ok = ~ws.clipped_start
        if not ok.any() or not nt.size:
            continue
        tg = ws.target[ok].astype(np.int64)
        st = ws.start[ok]
        mid = 0.5 * (st + ws.end[ok])
        hi = np.searchsorted(key, tg * span + mid)
        best = np.full(tg.size, np.inf)
        diff = np.full(tg.size, np.nan)
        for cand in (hi - 1, hi):
            c = np.clip(cand, 0, key.size - 1)
            valid = (cand >= 0) & (cand < key.size) & (nt[c] == tg)
            d = np.where(valid, np.abs(nmid[c] - mid), np.inf)
            better = d < best
            best = np.where(better, d, best)
            diff = np.where(better, st - nstart[c], diff)
        keep = best < max_shift
        b = np.searchsorted(edges, st[keep] / 3600.0, side="right") - 1
        inside = (b >= 0) & (b < nb)
        b, x = b[inside], diff[keep][inside]
        count += np.bincount(b, minlength=nb)
        total += np.bincount(b, weights=x, minlength=nb)
        total2 += np.bincount(b, weights=x * x, minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count
        var = (total2 - count * mean * mean) / (count - 1)
    sd = np.where(count >= 2, np.sqrt(np.maximum(var, 0.0)), np.nan)
    return 0.5 * (edges[:-1] + edges[1:]), sd, count


def rms_log_error(values: Sequence[float], paper: Sequence[float]) -> float:
    """Root mean square of ``log(value / paper)`` (inf if a value is 0).

    Examples
    --------
    >>> round(rms_log_error([2.0, 0.5], [1.0, 1.0]), 4)
    0.6931
    """
    v = np.asarray(values, dtype=float)
    p = np.asarray(paper, dtype=float)
    if v.shape != p.shape or not v.size:
        raise ValueError("values and paper must have one equal length")
    if (v <= 0).any():
        return math.inf
    return float(np.sqrt(np.mean(np.log(v / p) ** 2)))


def _bin_edges(horizon: float, bin_hours: float) -> NDArray[np.float64]:
    edges = np.arange(0.0, horizon / 3600.0 + bin_hours, bin_hours)
    edges = edges[edges <= horizon / 3600.0 + 1e-9]
    if edges[-1] < horizon / 3600.0:
        edges = np.append(edges, horizon / 3600.0)
    return edges


def binned_spread(
    spread: StartSpread, horizon: float, bin_hours: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Mean start-time spread of the complete windows per time bin.

    Parameters
    ----------
    spread
        Per-window spreads.
    horizon
        End of the time span, s.
    bin_hours
        Bin width, h.

    Returns
    -------
    hours, sd, count
        ``(B,)`` bin centres (h since epoch), mean sd of the windows
        starting in the bin (NaN if none) and their number.
    """
    edges = _bin_edges(horizon, bin_hours)
    ok = spread.complete & np.isfinite(spread.sd)
    h = spread.start[ok] / 3600.0
    b = np.clip(np.searchsorted(edges, h, side="right") - 1, 0,
                edges.size - 2)
    count = np.bincount(b, minlength=edges.size - 1)
    total = np.bincount(b, weights=spread.sd[ok], minlength=edges.size - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / count, np.nan)
    return 0.5 * (edges[:-1] + edges[1:]), mean, count


def case_sigma(scenario: Scenario) -> float:
    """Total (rms 3-D) initial position sd of a scenario, m."""
    return float(math.sqrt(sum(x * x for x in
                               scenario.uncertainty.position_sigma)))


@dataclass(frozen=True, eq=False)
class CaseSpread:
    """The study result of one uncertainty case."""

    case: str
    sigma: float
    spread: StartSpread
    mean_duration: float
    num_targets: int
    targets_with_window: int
    #: the case's ``[spread]`` settings
    settings: SpreadSettings = field(default_factory=SpreadSettings)
    #: the windows behind ``spread`` (starts read as ``settings`` say),
    #: kept when the case's statistic is pooled
    nominal: WindowSet | None = None
    samples: tuple[WindowSet, ...] = ()


def case_binned(
    res: CaseSpread, horizon: float, bin_hours: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The case's binned spread, by the statistic its settings name.

    :func:`binned_spread` of the per-window spreads (``"window-mean"``) or
    :func:`pooled_spread` of the windows (``"pooled"``).
    """
    if res.settings.statistic == "pooled":
        if res.nominal is None:
            raise ValueError(f"{res.case}: pooled statistic without windows")
        return pooled_spread(res.nominal, res.samples, horizon, bin_hours)
    return binned_spread(res.spread, horizon, bin_hours)


def spread_study(
    scenario_path: str | Path,
    *,
    cases: Sequence[str] | None = None,
    targets: int | None = 600,
    samples: int | None = None,
    seed: int | None = None,
    linear: bool = True,
    workers: int | None = None,
    progress: bool = True,
    max_shift: float = MAX_SHIFT,
    overrides: dict[str, object] | None = None,
) -> list[CaseSpread]:
    """Window start-time spread for each uncertainty case of a scenario.

    Parameters
    ----------
    scenario_path
        Scenario TOML with ``[cases.*]`` (e.g. models/paper.toml).
    cases
        Case names (default: every case of the file; its variants run
        only when named).
    targets
        Number of targets drawn from the scenario's source (None: the
        scenario's count).
    samples
        Sampled trajectories per case (default: the scenario's evaluation
        count, 100 in the paper's file).
    seed
        Seed (default: the scenario's). All cases use the same standard
        normal draws, scaled by each case's sigmas.
    linear
        Map the samples with the linearised (STM) ensemble (fast, default)
        instead of propagating each one.
    workers
        Processes for the nonlinear propagation.
    progress
        Progress bars on stderr.
    max_shift
        See :func:`match_start_times`.
    overrides
        Scenario settings to replace (see
        :func:`~tasking_opt.engine.scenario.load_scenario`), e.g. a shorter
        horizon or a lower gravity degree for a quick look.

    Returns
    -------
    list[CaseSpread]
        In the order of ``cases``.
    """
    from ..engine.orbit.initial import scenario_streams  # late: brahe

    base, over = _study_scenario(scenario_path, targets, seed, overrides)
    names = ([c for c in base.cases if c not in base.variants]
             if cases is None else list(cases))
    if not names:
        names = [base.case or base.name]
    n = base.evaluation_scenarios if samples is None else int(samples)
    _, eval_ss, target_ss = scenario_streams(base.seed)
    nominal = _Nominal.of(base, target_ss)
    results = []
    for name in names:
        sc = (load_scenario(scenario_path, case=name, **over)
              if name in base.cases else base)
        res = nominal.case_spread(
            sc, name, sample_count=n, stream=eval_ss, linear=linear,
            workers=workers, progress=progress, max_shift=max_shift)
        log.info("%s: %d windows, %.1f%% complete, sd at end %.3g s", name,
                 len(res.spread), 100 * res.spread.complete.mean(),
                 _final_sd(res, base.horizon))
        results.append(res)
    return results


def _study_scenario(scenario_path: str | Path, targets: int | None,
                    seed: int | None, overrides: dict[str, object] | None
                    ) -> tuple[Scenario, dict[str, object]]:
    """The scenario with the study's seed and target count, and the
    overrides that make it (applied again to each case)."""
    over: dict[str, object] = dict(overrides or {})
    if seed is not None:
        over["seed"] = seed
    base = load_scenario(scenario_path, **over)
    if targets is not None:
        src = base.targets
        tab: dict[str, object] = {"source": src.source, "count": targets}
        if src.path is not None:
            tab["path"] = str(Path(src.path).resolve())
        over["targets"] = tab
        base = load_scenario(scenario_path, **over)
    return base, over


@dataclass(frozen=True)
class _Nominal:
    """What every case shares: the targets, the initial state, the grid's
    rotations, and the nominal trajectory with its windows."""

    targets: Targets
    x0: NDArray
    rotations: NDArray
    nominal_eci: NDArray
    windows: WindowSet
    find_kw: dict[str, float]

    @classmethod
    def of(cls, base: Scenario, target_ss: np.random.SeedSequence
           ) -> _Nominal:
        # late imports: the orbit engine pulls in brahe
        from ..engine.generate import load_targets
        from ..engine.orbit.frames import grid_rotations, time_grid
        from ..engine.orbit.initial import initial_state
        from ..engine.orbit.propagate import propagate_eci, to_trajectories

        tg = load_targets(base, target_ss)
        x0 = initial_state(base)
        t = time_grid(base.horizon, base.grid_step)
        rot = grid_rotations(base.orbit.epoch, t)
        nominal_eci = propagate_eci(base, x0[None])
        nominal = to_trajectories(base, nominal_eci, rot)
        sensor = base.sensor
        kw = dict(max_off_nadir=sensor.max_off_nadir,
                  min_elevation=sensor.min_elevation, tol=0.01)
        nom_ws = find_windows(nominal, tg.lat, tg.lon, tg.alt, **kw)[0]
        return cls(tg, x0, rot, nominal_eci, nom_ws, kw)

    def case_spread(self, sc: Scenario, name: str, *, sample_count: int,
                    stream: np.random.SeedSequence, linear: bool,
                    workers: int | None, progress: bool, max_shift: float
                    ) -> CaseSpread:
        """Sample ``sample_count`` orbits of case ``sc`` and match their
        windows to the nominal ones."""
        from ..engine.orbit.initial import sample_deviations
        from ..engine.orbit.linear import linear_ensemble
        from ..engine.orbit.propagate import propagate

        tg, nom_ws = self.targets, self.windows
        dev = sample_deviations(sc.uncertainty, self.x0, sample_count, stream)
        if linear:
            traj = linear_ensemble(sc, self.x0, dev,
                                   nominal_eci=self.nominal_eci[0],
                                   rotations=self.rotations)
        else:
            traj = propagate(sc, self.x0 + dev, workers=workers,
                             progress=progress, rotations=self.rotations)
        ws = find_windows(traj, tg.lat, tg.lon, tg.alt, progress=progress,
                          **self.find_kw)
        mean_duration = float(nom_ws.duration.mean()) if len(nom_ws) \
            else math.nan
        step = sc.spread.edge_step
        if step > 0:
            nom_ws = grid_starts(nom_ws, step)
            ws = [grid_starts(w, step) for w in ws]
        pooled = sc.spread.statistic == "pooled"
        return CaseSpread(
            case=name,
            sigma=case_sigma(sc),
            spread=start_spread(nom_ws, ws, max_shift=max_shift),
            mean_duration=mean_duration,
            num_targets=len(tg),
            targets_with_window=int(np.unique(nom_ws.target).size),
            settings=sc.spread,
            nominal=nom_ws if pooled else None,
            samples=tuple(ws) if pooled else (),
        )


def _final_sd(res: CaseSpread, horizon: float) -> float:
    _, sd, _ = case_binned(res, horizon)
    good = sd[np.isfinite(sd)]
    return float(good[-1]) if good.size else math.nan


def _paper_points(sigma: float, table: dict[int, float]) -> list[
        tuple[float, float]]:
    for s, v in table.items():
        if math.isclose(sigma, s, rel_tol=0.01):
            return [(24.0, v)]
    return []


def write_study(
    results: Sequence[CaseSpread],
    out_dir: str | Path,
    horizon: float,
    bin_hours: float = 1.0,
) -> list[Path]:
    """Write the study: binned CSV, per-window CSV, Figures 1 and 2 (PNG).

    Files: ``start_spread.csv`` (case, sigma, bin, windows, mean sd, sd over
    mean duration, and the paper's value at 24 h where it has one),
    ``start_spread_windows.csv`` (every nominal window), ``figure1.png``
    and ``figure2.png``.

    Returns
    -------
    list[Path]
        The files written.
    """
    from ..plots import start_time_spread

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    binned = {r.case: case_binned(r, horizon, bin_hours) for r in results}
    table = out / "start_spread.csv"
    with atomic_write(table, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["case", "sigma_m", "hour_start", "hour_end", "windows",
                    "sd_start_s", "sd_over_mean_duration",
                    "mean_duration_s", "paper_sd_24h_s",
                    "paper_ratio_24h"])
        for r in results:
            hours, sd, count = binned[r.case]
            p1 = _paper_points(r.sigma, FIGURE1_SD_24H)
            p2 = _paper_points(r.sigma, FIGURE2_RATIO_24H)
            for h, v, c in zip(hours, sd, count, strict=True):
                # the paper's read-offs are at 24 h: put them in that bin
                last = h - bin_hours / 2 < 24.0 <= h + bin_hours / 2 + 1e-9
                w.writerow([
                    r.case, f"{r.sigma:g}", f"{h - bin_hours / 2:g}",
                    f"{min(h + bin_hours / 2, horizon / 3600):g}", int(c),
                    f"{v:.6g}", f"{v / r.mean_duration:.6g}",
                    f"{r.mean_duration:.2f}",
                    f"{p1[0][1]:g}" if p1 and last else "",
                    f"{p2[0][1]:g}" if p2 and last else "",
                ])
    windows = out / "start_spread_windows.csv"
    with atomic_write(windows, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["case", "sigma_m", "target", "start_s", "duration_s",
                    "sd_start_s", "matched", "samples"])
        for r in results:
            s = r.spread
            for i in range(len(s)):
                w.writerow([r.case, f"{r.sigma:g}", int(s.target[i]),
                            f"{s.start[i]:.3f}", f"{s.duration[i]:.3f}",
                            f"{s.sd[i]:.6g}", int(s.matched[i]),
                            s.num_samples])
    hours = next(iter(binned.values()))[0] if binned else np.zeros(0)
    # draw the paper's 24 h points only when our curves reach 24 h
    show = horizon >= 24 * 3600.0 - 1e-6
    fig1 = start_time_spread(
        hours,
        {r.case: binned[r.case][1] for r in results},
        out / "figure1.png",
        paper={r.case: _paper_points(r.sigma, FIGURE1_SD_24H)
               for r in results} if show else None,
        title="Figure 1: sd of window start time vs time since epoch",
    )
    fig2 = start_time_spread(
        hours,
        {r.case: binned[r.case][1] / r.mean_duration for r in results},
        out / "figure2.png",
        paper={r.case: _paper_points(r.sigma, FIGURE2_RATIO_24H)
               for r in results} if show else None,
        ylabel="sd of start time / mean window duration",
        title="Figure 2: start-time sd over mean window duration",
    )
    return [table, windows, fig1, fig2]
