"""Longest chains of collects on the compact transition structure, compiled.

A plan is a chain of collects, each of which may follow the one before.
The compact structure of :mod:`tasking_opt.engine.agility` says which:

* every collect with index ``>= far[a]`` may follow ``a`` (a suffix);
* for each CSR entry ``e`` of row ``a``, every collect of the window of
  ``first[e]`` from ``first[e]`` on may follow ``a`` (a window tail).

So the longest chain for any collect weights is a DP over collects in
start order that never lists arcs:

    g(a) = w(a) + max(0, SG(far[a]), max_e SW(first[e]))

with ``SG(i)`` the best ``g`` at index ``>= i`` and ``SW(i)`` the best
``g`` in ``i``'s window from ``i`` on. Every successor starts later, so in
decreasing start order its value is final; ``SG`` is extended lazily down
to the queried index (it only ever touches successors), so one pass is
``O(n + nnz)``. The forward values ``f(a)`` (best chain *ending* at ``a``)
run in increasing start order, with a Fenwick tree of prefix maxima keyed
by ``far`` and the entries grouped by the window they enter.

The DP is sequential in time (a batch of mutually independent collects
holds about one collect on a paper day), so it is compiled with numba; a
pass is a fraction of a second even on days of 10^5 collects. It reads the
instance's own arrays, so it needs no per-entry copies (a per-entry list
would need tens of GB on the largest days). Values are exact sums (no
potentials), ties go to the lowest index.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...transitions import Transitions

__all__ = [
    "ChainStructure", "chain_values", "longest_chain", "longest_chain_no_return",
    "repair",
]


@dataclass(frozen=True)
class ChainStructure:
    """The arrays the chain DP reads, for all collects or a subset.

    Attributes
    ----------
    order
        ``(m,)`` collects by increasing start (ties by index).
    far
        ``(m,)`` every collect ``>= far[a]`` may follow ``a``.
    ptr, first
        CSR entries: row ``a`` holds ``first[ptr[a]:ptr[a+1]]``, the first
        collect of a window tail that may follow ``a``.
    same_next
        ``(m,)`` bool: collect ``a + 1`` is in ``a``'s window.
    """

    order: NDArray[np.int64]
    far: NDArray[np.integer]
    ptr: NDArray[np.integer]
    first: NDArray[np.integer]
    same_next: NDArray[np.bool_]
    _reverse: dict[str, NDArray] = field(
        default_factory=dict, repr=False, compare=False
    )

    @property
    def size(self) -> int:
        return int(self.far.shape[0])

    @classmethod
    def from_arrays(
        cls,
        start: NDArray[np.floating],
        far: NDArray[np.integer],
        ptr: NDArray[np.integer],
        first: NDArray[np.integer],
        window: NDArray[np.integer],
    ) -> ChainStructure:
        """Structure from the compact arrays and each collect's window.

        Parameters
        ----------
        start
            ``(m,)`` start time of each collect.
        far, ptr, first
            As in :class:`~tasking_opt.engine.agility.Transitions` (global or
            local indices; windows must be contiguous index ranges).
        window
            ``(m,)`` window of each collect.
        """
        m = int(far.shape[0])
        same = np.zeros(m, dtype=bool)
        if m > 1:
            same[:-1] = window[1:] == window[:-1]
        # increasing start; equal starts cannot follow each other
        order = np.argsort(np.asarray(start), kind="stable").astype(np.int64)
        return cls(order, far, ptr, first, same)

    @classmethod
    def from_transitions(
        cls, transitions: Transitions, start: NDArray[np.floating],
        target: NDArray[np.integer] | None = None,
    ) -> ChainStructure:
        """Structure of a whole instance.

        Parameters
        ----------
        transitions, start
            The instance's transitions and collect start times.
        target
            If given, each collect's target: entries into a window of the
            collect's own target are dropped (no feasible plan uses them;
            the relaxed paths become target-aware), and so are entries at
            or past ``far`` (the far suffix covers them). This builds one
            new entry array (the kept entries, in the instance's index
            dtype) in two compiled passes; without ``target`` the
            instance's own arrays are used, with no copies.
        """
        t = transitions
        if target is None:
            return cls.from_arrays(start, t.far, t.ptr, t.first, t.window_of)
        ptr, first = _drop_own_windows(
            np.asarray(t.ptr), np.asarray(t.first), np.asarray(t.far),
            np.asarray(target),
        )
        return cls.from_arrays(start, t.far, ptr, first, t.window_of)

    def window_ids(self) -> NDArray[np.int64]:
        """``(m,)`` window number of each collect, counted from 0."""
        r = self._reverse
        if "wid" not in r:
            wid = np.zeros(self.size, dtype=np.int64)
            if self.size > 1:
                wid[1:] = np.cumsum(~self.same_next[:-1])
            r["wid"] = wid
        return r["wid"]

    def reverse(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Entries grouped by the window they enter (for forward values).

        Returns
        -------
        wid, wpos, rto, rfrom
            Window number of each collect, the first reverse entry of each
            window (one more at the end), and the entries sorted by the
            collect they enter (``rto``) with their rows (``rfrom``).
        """
        r = self._reverse
        if "rto" not in r:
            m = self.size
            counts = np.diff(np.asarray(self.ptr, dtype=np.int64))
            rfrom = np.repeat(np.arange(m, dtype=np.int64), counts)
            srt = np.argsort(self.first, kind="stable")
            rto = np.asarray(self.first)[srt]
            rfrom = rfrom[srt]
            wstart = np.flatnonzero(np.r_[True, ~self.same_next[:-1]]) \
                if m else np.zeros(0, dtype=np.int64)
            wpos = np.searchsorted(rto, np.r_[wstart, m], side="left")
            r.update(wpos=wpos.astype(np.int64), rto=rto, rfrom=rfrom)
        return self.window_ids(), r["wpos"], r["rto"], r["rfrom"]


@numba.njit(cache=True, nogil=True)
def _drop_own_windows(ptr, first, far, target):  # pragma: no cover
    # two passes (count, fill) so that the only large allocation is the
    # kept entries (10^8 and more on the largest days)
    n = far.shape[0]
    out_ptr = np.zeros(n + 1, dtype=np.int64)
    k = 0
    for a in range(n):
        for e in range(ptr[a], ptr[a + 1]):
            b = first[e]
            if b < far[a] and target[b] != target[a]:
                k += 1
        out_ptr[a + 1] = k
    out = np.empty(k, dtype=first.dtype)
    k = 0
    for a in range(n):
        for e in range(ptr[a], ptr[a + 1]):
            b = first[e]
            if b < far[a] and target[b] != target[a]:
                out[k] = b
                k += 1
    return out_ptr, out


@numba.njit(cache=True, nogil=True)
def _backward(w, order, far, ptr, first, same_next):  # pragma: no cover
    n = w.shape[0]
    val = np.zeros(n)
    nxt = np.full(n, -1, dtype=np.int64)
    sw = np.zeros(n)                          # best in own window, >= i
    swi = np.full(n, -1, dtype=np.int64)
    sg = np.full(n + 1, -np.inf)              # best at index >= i (lazy)
    sgi = np.full(n + 1, -1, dtype=np.int64)
    g = n                                     # sg[g:] is final
    for k in range(n - 1, -1, -1):
        c = order[k]
        best = 0.0
        arg = -1
        f = far[c]
        if f < n:
            while g > f:
                g -= 1
                if val[g] >= sg[g + 1]:
                    sg[g] = val[g]
                    sgi[g] = g
                else:
                    sg[g] = sg[g + 1]
                    sgi[g] = sgi[g + 1]
            if sg[f] > best:
                best = sg[f]
                arg = sgi[f]
        for e in range(ptr[c], ptr[c + 1]):
            i = first[e]
            if sw[i] > best:
                best = sw[i]
                arg = swi[i]
        v = w[c] + best
        val[c] = v
        nxt[c] = arg
        if same_next[c] and sw[c + 1] > v:
            sw[c] = sw[c + 1]
            swi[c] = swi[c + 1]
        else:
            sw[c] = v
            swi[c] = c
    return val, nxt


@numba.njit(cache=True, nogil=True)
def _forward(w, order, far, wid, wpos, rto, rfrom):  # pragma: no cover
    n = w.shape[0]
    val = np.zeros(n)
    tree = np.full(n + 1, -np.inf)  # Fenwick: prefix max keyed by far
    pos = wpos[:-1].copy()          # next reverse entry of each window
    wbest = np.full(pos.shape[0], -np.inf)
    for k in range(n):
        c = order[k]
        best = 0.0
        j = c + 1
        while j > 0:
            if tree[j] > best:
                best = tree[j]
            j -= j & (-j)
        v_ = wid[c]
        q = pos[v_]
        end = wpos[v_ + 1]
        rb = wbest[v_]
        # entries into c's window at or before c: their rows start earlier
        while q < end and rto[q] <= c:
            p = rfrom[q]
            if val[p] > rb:
                rb = val[p]
            q += 1
        pos[v_] = q
        wbest[v_] = rb
        if rb > best:
            best = rb
        v = w[c] + best
        val[c] = v
        j = far[c] + 1
        while j <= n:
            if v > tree[j]:
                tree[j] = v
            j += j & (-j)
    return val


@numba.njit(cache=True, nogil=True)
def _top2(x1v, x1w, x1a, x2v, x2w, x2a, v, vw, va):  # pragma: no cover
    """Best two of (value, window, arg) from different windows, with ties
    to the newcomer (the lower index, as collects come in decreasing
    index order)."""
    if vw == x1w:
        if v >= x1v:
            x1v, x1a = v, va
    elif v >= x1v:
        x2v, x2w, x2a = x1v, x1w, x1a
        x1v, x1w, x1a = v, vw, va
    elif v > x2v:
        x2v, x2w, x2a = v, vw, va
    return x1v, x1w, x1a, x2v, x2w, x2a


@numba.njit(cache=True, nogil=True)
def _take(c1v, c1w, c1a, c1f, c2v, c2a, c2f,  # pragma: no cover
          cv, cw, ca, cf):
    """Continuation candidate into the best two by window (strict: the
    first candidate of equal value stays)."""
    if cw == c1w:
        if cv > c1v:
            c1v, c1a, c1f = cv, ca, cf
    elif cv > c1v:
        c2v, c2a, c2f = c1v, c1a, c1f
        c1v, c1w, c1a, c1f = cv, cw, ca, cf
    elif cv > c2v:
        c2v, c2a, c2f = cv, ca, cf
    return c1v, c1w, c1a, c1f, c2v, c2a, c2f


@numba.njit(cache=True, nogil=True)
def _backward_no_return(  # pragma: no cover
        w, win, order, far, ptr, first, same_next):
    n = w.shape[0]
    # per collect: best continuation (value, its window, arg, via suffix)
    # and the best one into another window
    b1 = np.zeros(n)
    w1 = np.full(n, -1, np.int64)
    a1 = np.full(n, -1, np.int64)
    f1 = np.zeros(n, np.bool_)
    b2 = np.full(n, -np.inf)
    a2 = np.full(n, -1, np.int64)
    f2 = np.zeros(n, np.bool_)
    # window tails: best two g by the window they continue into (T1, T2),
    # and the best second-best value h (S)
    T1v = np.full(n, -np.inf)
    T1w = np.full(n, -2, np.int64)
    T1a = np.full(n, -1, np.int64)
    T2v = np.full(n, -np.inf)
    T2a = np.full(n, -1, np.int64)
    Sv = np.full(n, -np.inf)
    Sa = np.full(n, -1, np.int64)
    # suffix (lazy): best two g by the window of the collect itself
    G1v = np.full(n + 1, -np.inf)
    G1w = np.full(n + 1, -2, np.int64)
    G1a = np.full(n + 1, -1, np.int64)
    G2v = np.full(n + 1, -np.inf)
    G2w = np.full(n + 1, -2, np.int64)
    G2a = np.full(n + 1, -1, np.int64)
    gptr = n
    for k in range(n - 1, -1, -1):
        d = order[k]
        Wd = win[d]
        # the empty continuation: value 0, window -1
        c1v, c1w, c1a, c1f = 0.0, -1, -1, False
        c2v, c2a, c2f = -np.inf, -1, False
        fd = far[d]
        if fd < n:
            while gptr > fd:
                gptr -= 1
                e = gptr
                (G1v[e], G1w[e], G1a[e], G2v[e], G2w[e], G2a[e]) = _top2(
                    G1v[e + 1], G1w[e + 1], G1a[e + 1], G2v[e + 1],
                    G2w[e + 1], G2a[e + 1], w[e] + b1[e], win[e], e)
            if G1a[fd] >= 0:
                c1v, c1w, c1a, c1f, c2v, c2a, c2f = _take(
                    c1v, c1w, c1a, c1f, c2v, c2a, c2f,
                    G1v[fd], G1w[fd], G1a[fd], True)
            if G2a[fd] >= 0:
                c1v, c1w, c1a, c1f, c2v, c2a, c2f = _take(
                    c1v, c1w, c1a, c1f, c2v, c2a, c2f,
                    G2v[fd], G2w[fd], G2a[fd], True)
        for q in range(ptr[d], ptr[d + 1]):
            i = first[q]
            if T1a[i] < 0:
                continue
            if T1w[i] != Wd:
                cv, ca = T1v[i], T1a[i]
            elif T2v[i] >= Sv[i]:
                cv, ca = T2v[i], T2a[i]
            else:
                cv, ca = Sv[i], Sa[i]
            if ca < 0:
                continue
            c1v, c1w, c1a, c1f, c2v, c2a, c2f = _take(
                c1v, c1w, c1a, c1f, c2v, c2a, c2f, cv, win[i], ca, False)
        b1[d], w1[d], a1[d], f1[d] = c1v, c1w, c1a, c1f
        b2[d], a2[d], f2[d] = c2v, c2a, c2f
        # the window tail from d on
        if same_next[d]:
            j = d + 1
            x1v, x1w, x1a, x2v, x2a = T1v[j], T1w[j], T1a[j], T2v[j], T2a[j]
            sv, sa = Sv[j], Sa[j]
        else:
            x1v, x1w, x1a, x2v, x2a = -np.inf, -2, -1, -np.inf, -1
            sv, sa = -np.inf, -1
        # (the second's window is not needed here)
        T1v[d], T1w[d], T1a[d], T2v[d], _, T2a[d] = _top2(
            x1v, x1w, x1a, x2v, -2, x2a, w[d] + c1v, c1w, d)
        h = w[d] + c2v
        if h >= sv:
            sv, sa = h, d
        Sv[d], Sa[d] = sv, sa
    return b1, w1, a1, f1, b2, a2, f2


def longest_chain(
    cs: ChainStructure, weights: NDArray[np.floating]
) -> tuple[float, NDArray[np.int64], NDArray[np.float64]]:
    """Maximum-weight chain of collects (targets may repeat).

    Parameters
    ----------
    cs
        The structure.
    weights
        ``(m,)`` collect weights (any sign).

    Returns
    -------
    value, path, g
        Its value (``>= 0``: the empty chain), its collects in time order
        (collects of weight 0 only pass through and are left out, which
        keeps the chain feasible by transitivity), and ``g[a]``, the best
        value of a chain starting at ``a`` (``w_a`` included).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> cs = ChainStructure.from_transitions(inst.transitions,
    ...                                      inst.collects.start)
    >>> best, path, g = longest_chain(cs, np.ones(3))
    >>> best, path.tolist(), g.tolist()
    (3.0, [0, 1, 2], [3.0, 2.0, 1.0])
    """
    w = np.ascontiguousarray(weights, dtype=np.float64)
    m = cs.size
    if m == 0:
        return 0.0, np.zeros(0, dtype=np.int64), np.zeros(0)
    val, nxt = _backward(w, cs.order, cs.far, cs.ptr, cs.first, cs.same_next)
    c = int(np.argmax(val))
    total = float(val[c])
    if total <= 0:
        return 0.0, np.zeros(0, dtype=np.int64), val
    path = []
    while c >= 0:
        if w[c] != 0:
            path.append(c)
        c = int(nxt[c])
    return total, np.asarray(path, dtype=np.int64), val


def chain_values(
    cs: ChainStructure, weights: NDArray[np.floating]
) -> NDArray[np.float64]:
    """``f[a]``: the best value of a chain *ending* at ``a`` (``w_a`` in).

    Parameters
    ----------
    cs, weights
        As in :func:`longest_chain`.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> cs = ChainStructure.from_transitions(inst.transitions,
    ...                                      inst.collects.start)
    >>> chain_values(cs, np.ones(3)).tolist()
    [1.0, 2.0, 3.0]
    """
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if cs.size == 0:
        return np.zeros(0)
    wid, wpos, rto, rfrom = cs.reverse()
    return _forward(w, cs.order, cs.far, wid, wpos, rto, rfrom)


def longest_chain_no_return(
    cs: ChainStructure, weights: NDArray[np.floating]
) -> tuple[float, NDArray[np.int64]]:
    """Longest chain that never re-enters a window it has just left.

    A relaxed chain may take ``X`` (window ``W``), then ``Y``, then ``X``
    again in ``W`` a few seconds later, through a window-tail entry of
    ``Y``; no feasible plan does. Here the state is the collect and the
    window of the collect before it, and an entry may not lead back into
    that window. Each collect keeps its best and its second-best
    continuation into a *different* window, and each window tail keeps the
    best and second-best values by the window those continue into, plus
    the best second-best value, so the excluded case is exact in O(1).
    Jumps through the far suffix keep the plain values (an over-estimate,
    so the value is still an upper bound on every feasible plan).

    At good multipliers most of the plain chain's repeated targets are
    such returns, so excluding them lowers the Lagrangian bound markedly.

    Parameters
    ----------
    cs, weights
        As in :func:`longest_chain`.

    Returns
    -------
    value, path
        The chain's value (``>= 0``) and its collects in time order
        (weight-0 collects left out); ``value`` is its exact weight.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> cs = ChainStructure.from_transitions(
    ...     inst.transitions, inst.collects.start, inst.collects.target)
    >>> val, path = longest_chain_no_return(cs, np.array([1.0, -1.0, 2.0]))
    >>> val, path.tolist()
    (3.0, [0, 2])
    """
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if cs.size == 0:
        return 0.0, np.zeros(0, dtype=np.int64)
    win = cs.window_ids()
    b1, w1, a1, f1, _, a2, f2 = _backward_no_return(
        w, win, cs.order, cs.far, cs.ptr, cs.first, cs.same_next)
    g = w + b1
    d = int(np.argmax(g))
    total = float(g[d])
    if total <= 0:
        return 0.0, np.zeros(0, dtype=np.int64)
    path = []
    prev_win = -3  # none: the first collect, or reached through the suffix
    while d >= 0:
        if w[d] != 0:
            path.append(d)
        if w1[d] != prev_win:
            nxt, via_suffix = a1[d], f1[d]
        else:
            nxt, via_suffix = a2[d], f2[d]
        # a suffix jump was valued without the exclusion: follow it so
        prev_win = -3 if via_suffix else int(win[d])
        d = int(nxt)
    return total, np.asarray(path, dtype=np.int64)


def repair(
    path: ArrayLike, target: NDArray[np.int64], weights: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Keep each target's best collect of ``path`` (first on ties).

    Parameters
    ----------
    path
        Feasible collect sequence, targets may repeat.
    target
        ``(n,)`` target of each collect.
    weights
        ``(n,)`` collect weights.

    Returns
    -------
    numpy.ndarray
        The kept collects, in path order.

    Examples
    --------
    >>> repair([0, 1, 2], np.array([5, 5, 6]), np.array([1.0, 2.0, 1.0]))
    array([1, 2])
    """
    p = np.asarray(path, dtype=np.int64)
    if p.size == 0:
        return p
    t = target[p]
    # sort by (target, -weight, position) and keep the first of each target
    order = np.lexsort((np.arange(p.size), -weights[p], t))
    first = np.ones(order.size, dtype=bool)
    first[1:] = t[order][1:] != t[order][:-1]
    keep = np.sort(order[first])
    return p[keep]
