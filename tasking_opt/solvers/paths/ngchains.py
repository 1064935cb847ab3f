"""Longest chains that remember the windows they visited (ng-memory).

The no-return chain of :func:`~tasking_opt.solvers.paths.chains.
longest_chain_no_return` forbids ``X, Y, X`` in one window; a relaxed chain
may still take ``X, Y, Z, X`` there, and at good multipliers many of its
repeated targets are such returns. Here every partial chain carries a
small *memory*, as the ng-route relaxations of vehicle routing do: the
windows of its collects that are still open, and a collect may not
extend a chain whose memory holds its own target. No feasible plan takes
a target twice, so each feasible plan is still a chain of the relaxation
and the value an upper bound.

The DP runs backwards in start order over the compact structure of
:mod:`tasking_opt.solvers.paths.chains`. Each collect keeps up to ``labels``
partial chains starting at it, ``(value, memory)``; a label dominates
another of at most its value whose memory holds its own. Window tails and
the far suffix keep the best labels of their collects the same way. When
more labels survive than fit, the last slot becomes a *catch-all*: the
best value of those dropped with the intersection of their memories. A
catch-all covers every chain the dropped labels covered, so the value is
an upper bound on every feasible plan for any ``labels`` and ``memory``
(a small ``labels`` only makes it weaker). A memory forgets a window once
the chain reaches back before the window opened (no earlier collect can
be in it), and keeps at most ``memory`` windows, the latest-opened.

Each memory also has a 64-bit mask of its targets (bit ``t mod 64``), so
most membership and subset tests are one AND.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from .chains import ChainStructure

__all__ = ["LABELS", "MEMORY", "NgChains"]

#: labels kept per collect, window tail and suffix position
LABELS = 8
#: windows a memory holds
MEMORY = 8

_NEG = -np.inf


@numba.njit(cache=True, nogil=True)
def _bit(t):  # pragma: no cover
    return np.uint64(1) << np.uint64(t & 63)


@numba.njit(cache=True, nogil=True)
def _subset(a, ab, b, bb):  # pragma: no cover
    """Memory ``a`` (mask ``ab``) within memory ``b`` (mask ``bb``)."""
    if ab & ~bb:
        return False
    for x in a:
        if x < 0:
            continue
        hit = False
        for y in b:
            if y == x:
                hit = True
                break
        if not hit:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _holds(m, mb, wtgt, t):  # pragma: no cover
    """Memory ``m`` holds a window of target ``t``."""
    if not (mb & _bit(t)):
        return False
    for x in m:  # noqa: SIM110 (numba: a plain loop)
        if x >= 0 and wtgt[x] == t:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _only(m, x):  # pragma: no cover
    """Memory ``m`` holds no window but ``x``."""
    for y in m:  # noqa: SIM110 (numba: a plain loop)
        if y >= 0 and y != x:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def _mask(m, wtgt):  # pragma: no cover
    b = np.uint64(0)
    for x in m:
        if x >= 0:
            b |= _bit(wtgt[x])
    return b


@numba.njit(cache=True, nogil=True)
def _to_pool(pool, pm, v, on, ok, mem, wtgt):  # pragma: no cover
    """Add a dropped label to the catch-all: best value, common memory."""
    if pool[0] == 0:
        pm[:] = mem
        pool[1], pool[2], pool[3] = v, on, ok
    else:
        for i in range(pm.shape[0]):
            x = pm[i]
            if x < 0:
                continue
            hit = False
            for y in mem:
                if y == x:
                    hit = True
                    break
            if not hit:
                pm[i] = -1
        if v > pool[1]:
            pool[1], pool[2], pool[3] = v, on, ok
    pool[0] += 1
    return _mask(pm, wtgt)


@numba.njit(cache=True, nogil=True)
def _insert(kv, kn, kk, km, kb, size, pool, pm, pb,  # pragma: no cover
            v, on, ok, mem, mb, wtgt):
    """Label ``(v, origin on/ok, mem)`` into the kept list (sorted by value,
    at most ``len(kv) - 1``) or the catch-all. Returns (size, pool mask)."""
    cap = kv.shape[0] - 1
    if pool[0] > 0 and v <= pool[1] and _subset(pm, pb, mem, mb):
        return size, pb  # the catch-all covers it already
    for i in range(size):
        if kv[i] >= v and _subset(km[i], kb[i], mem, mb):
            return size, pb
    j = 0
    for i in range(size):
        if kv[i] <= v and _subset(mem, mb, km[i], kb[i]):
            continue  # the new label dominates it
        if j != i:
            kv[j], kn[j], kk[j], kb[j] = kv[i], kn[i], kk[i], kb[i]
            km[j, :] = km[i, :]
        j += 1
    size = j
    pos = size
    while pos > 0 and kv[pos - 1] < v:
        pos -= 1
    if pos >= cap:
        return size, _to_pool(pool, pm, v, on, ok, mem, wtgt)
    if size == cap:
        size -= 1
        pb = _to_pool(pool, pm, kv[size], kn[size], kk[size], km[size],
                      wtgt)
    for i in range(size, pos, -1):
        kv[i], kn[i], kk[i], kb[i] = kv[i - 1], kn[i - 1], kk[i - 1], kb[i - 1]
        km[i, :] = km[i - 1, :]
    kv[pos], kn[pos], kk[pos], kb[pos] = v, on, ok, mb
    km[pos, :] = mem
    return size + 1, pb


@numba.njit(cache=True, nogil=True)
def _store(V, N, Kx, M, B, row, kv, kn, kk, km, kb, size,  # pragma: no cover
           pool, pm, pb):
    """Write the kept list (and the catch-all, last) into row ``row``."""
    V[row, :] = _NEG
    N[row, :] = -1
    Kx[row, :] = -1
    M[row, :, :] = -1
    B[row, :] = 0
    for j in range(size):
        V[row, j], N[row, j], Kx[row, j], B[row, j] = kv[j], kn[j], kk[j], kb[j]
        M[row, j, :] = km[j]
    if pool[0] > 0:
        V[row, size] = pool[1]
        N[row, size] = int(pool[2])
        Kx[row, size] = int(pool[3])
        M[row, size, :] = pm
        B[row, size] = pb


@numba.njit(cache=True, nogil=True)
def _extend(out, m, wd, wopen, sd, wtgt):  # pragma: no cover
    """``out`` = window ``wd`` and the windows of ``m`` opened before
    ``sd``, the latest-opened first when they do not all fit."""
    S = out.shape[0]
    out[:] = -1
    out[0] = wd
    k = 1
    for x in m:
        if x < 0 or x == wd or not (wopen[x] < sd):
            continue
        if k < S:
            out[k] = x
            k += 1
        elif S > 1:
            lo = 1
            for i in range(2, S):
                if wopen[out[i]] < wopen[out[lo]]:
                    lo = i
            if wopen[x] > wopen[out[lo]]:
                out[lo] = x
    return _mask(out, wtgt)


@numba.njit(cache=True, nogil=True)
def _merge_row(kv, kn, kk, km, kb, size, pool, pm, pb,  # pragma: no cover
               V, N, Kx, M, B, row, own, wtgt):
    """Insert the labels of row ``row`` as they are; their origin is the
    row itself (``own``: a collect's labels) or the one they store."""
    for j in range(V.shape[1]):
        if V[row, j] > _NEG:
            if own:
                on, ok = row, j
            else:
                on, ok = N[row, j], Kx[row, j]
            size, pb = _insert(kv, kn, kk, km, kb, size, pool, pm, pb,
                               V[row, j], on, ok, M[row, j], B[row, j], wtgt)
    return size, pb


@numba.njit(cache=True, nogil=True)
def _backward_ng(w, win, wtgt, wopen, start, order, far,  # pragma: no cover
                 ptr, first, same_next, K, S):
    n = w.shape[0]
    # labels of each collect (chains starting there), of each window tail
    # (its collects from this one on) and of each suffix (indices >= i);
    # value, origin (collect, slot), memory and its mask
    LV = np.full((n, K), _NEG)
    LN = np.full((n, K), -1, np.int64)
    LK = np.full((n, K), -1, np.int64)
    LM = np.full((n, K, S), -1, np.int32)
    LB = np.zeros((n, K), np.uint64)
    TV = np.full((n, K), _NEG)
    TN = np.full((n, K), -1, np.int64)
    TK = np.full((n, K), -1, np.int64)
    TM = np.full((n, K, S), -1, np.int32)
    TB = np.zeros((n, K), np.uint64)
    GV = np.full((n + 1, K), _NEG)
    GN = np.full((n + 1, K), -1, np.int64)
    GK = np.full((n + 1, K), -1, np.int64)
    GM = np.full((n + 1, K, S), -1, np.int32)
    GB = np.zeros((n + 1, K), np.uint64)
    kv = np.empty(K)
    kn = np.empty(K, np.int64)
    kk = np.empty(K, np.int64)
    km = np.empty((K, S), np.int32)
    kb = np.zeros(K, np.uint64)
    pool = np.zeros(4)
    pm = np.empty(S, np.int32)
    mem = np.empty(S, np.int32)
    gptr = n
    for step in range(n - 1, -1, -1):
        d = order[step]
        wd = win[d]
        td = wtgt[wd]
        sd = start[d]
        fd = far[d]
        if fd < n:
            # extend the suffix labels down to far[d] (all start later)
            while gptr > fd:
                gptr -= 1
                e = gptr
                pool[0] = 0
                size, pb = _merge_row(kv, kn, kk, km, kb, 0, pool, pm,
                                      np.uint64(0), GV, GN, GK, GM, GB,
                                      e + 1, False, wtgt)
                size, pb = _merge_row(kv, kn, kk, km, kb, size, pool, pm, pb,
                                      LV, LN, LK, LM, LB, e, True, wtgt)
                _store(GV, GN, GK, GM, GB, e, kv, kn, kk, km, kb, size,
                       pool, pm, pb)
        size = 0
        pool[0] = 0
        pb = np.uint64(0)
        mem[:] = -1
        mem[0] = wd
        size, pb = _insert(kv, kn, kk, km, kb, size, pool, pm, pb, w[d],
                           -1, -1, mem, _bit(td), wtgt)
        if fd < n:
            for j in range(K):
                if GV[fd, j] == _NEG:
                    break
                if _holds(GM[fd, j], GB[fd, j], wtgt, td):
                    continue
                v = w[d] + GV[fd, j]
                # every label of d holds d's window: a catch-all holding
                # nothing else covers any lower one (the catch-all of the
                # source, last, may be higher: no break)
                if pool[0] > 0 and v <= pool[1] and _only(pm, wd):
                    continue
                mb = _extend(mem, GM[fd, j], wd, wopen, sd, wtgt)
                size, pb = _insert(kv, kn, kk, km, kb, size, pool, pm, pb,
                                   v, GN[fd, j], GK[fd, j], mem, mb, wtgt)
        for q in range(ptr[d], ptr[d + 1]):
            i = first[q]
            # the first label is the tail's best (a catch-all is never
            # above it): skip a tail the catch-all covers whole
            if TV[i, 0] == _NEG or (pool[0] > 0 and w[d] + TV[i, 0] <= pool[1]
                                    and _only(pm, wd)):
                continue
            for j in range(K):
                if TV[i, j] == _NEG:
                    break
                if _holds(TM[i, j], TB[i, j], wtgt, td):
                    continue
                v = w[d] + TV[i, j]
                if pool[0] > 0 and v <= pool[1] and _only(pm, wd):
                    continue
                mb = _extend(mem, TM[i, j], wd, wopen, sd, wtgt)
                size, pb = _insert(kv, kn, kk, km, kb, size, pool, pm, pb,
                                   v, TN[i, j], TK[i, j], mem, mb, wtgt)
        _store(LV, LN, LK, LM, LB, d, kv, kn, kk, km, kb, size, pool, pm, pb)
        # the window tail from d on
        pool[0] = 0
        size, pb = _merge_row(kv, kn, kk, km, kb, 0, pool, pm, np.uint64(0),
                              LV, LN, LK, LM, LB, d, True, wtgt)
        if same_next[d]:
            size, pb = _merge_row(kv, kn, kk, km, kb, size, pool, pm, pb,
                                  TV, TN, TK, TM, TB, d + 1, False, wtgt)
        _store(TV, TN, TK, TM, TB, d, kv, kn, kk, km, kb, size, pool, pm, pb)
    return LV[:, 0].copy(), LN, LK


class NgChains:
    """Longest chains with window memory, for any collect weights.

    Parameters
    ----------
    cs
        The chain structure (entries into a window of the collect's own
        target dropped: :meth:`ChainStructure.from_transitions` with
        ``target``).
    start
        ``(m,)`` collect start times.
    target
        ``(m,)`` target of each collect.
    labels
        Labels kept per collect (at least 2; the last is the catch-all).
    memory
        Windows a memory holds (at least 1).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> c = inst.collects
    >>> cs = ChainStructure.from_transitions(inst.transitions, c.start,
    ...                                      c.target)
    >>> value, path = NgChains(cs, c.start, c.target).best_path(
    ...     np.ones(inst.num_collects))
    >>> float(value), path.tolist()
    (3.0, [0, 1, 2])
    """

    def __init__(
        self, cs: ChainStructure, start: NDArray[np.floating],
        target: NDArray[np.integer], labels: int = LABELS,
        memory: int = MEMORY,
    ) -> None:
        if labels < 2 or memory < 1:
            raise ValueError(f"NgChains needs labels >= 2 and memory >= 1, "
                             f"got {labels} and {memory}")
        self.cs = cs
        self.m = cs.size
        self.labels = int(labels)
        self.memory = int(memory)
        self.start = np.ascontiguousarray(start, dtype=np.float64)
        self.win = cs.window_ids()
        nw = int(self.win[-1]) + 1 if self.win.size else 0
        self.wtgt = np.zeros(nw, dtype=np.int64)
        self.wtgt[self.win] = np.asarray(target, dtype=np.int64)
        self.wopen = np.full(nw, np.inf)
        np.minimum.at(self.wopen, self.win, self.start)

    @classmethod
    def of_instance(
        cls, instance: Instance, cs: ChainStructure | None = None,
        labels: int = LABELS, memory: int = MEMORY,
    ) -> NgChains:
        """Over all collects of ``instance`` (``cs``: its target-aware
        chain structure, if already built)."""
        c = instance.collects
        start = instance.chain_start  # chain order for a fleet
        if cs is None:
            cs = ChainStructure.from_transitions(instance.transitions,
                                                 start, c.target)
        return cls(cs, start, c.target, labels, memory)

    @staticmethod
    def memory_estimate(num_collects: int, labels: int = LABELS,
                        memory: int = MEMORY) -> int:
        """Bytes of one DP pass's work arrays: three label tables (per
        collect, window tail and suffix), each label a value, an origin
        (two int64), a mask and ``memory`` int32 windows."""
        return 3 * num_collects * labels * (32 + 4 * memory)

    def _run(self, weights: NDArray[np.floating]) -> tuple[
            NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
        w = np.ascontiguousarray(weights, dtype=np.float64)
        cs = self.cs
        return _backward_ng(
            w, self.win, self.wtgt, self.wopen, self.start, cs.order,
            cs.far, cs.ptr, cs.first, cs.same_next, self.labels, self.memory)

    def values(self, weights: NDArray[np.floating]) -> NDArray[np.float64]:
        """``(m,)`` for each collect the longest chain starting there
        (its own weight included): an upper bound on every feasible
        sequence of collects that starts there."""
        if self.cs.size == 0:
            return np.zeros(0)
        return self._run(weights)[0]

    def best_path(
        self, weights: NDArray[np.floating],
    ) -> tuple[float, NDArray[np.int64]]:
        """The longest chain's value (``>= 0``) and its collects in time
        order (weight-0 collects left out); the value is its exact weight.
        """
        w = np.ascontiguousarray(weights, dtype=np.float64)
        if self.cs.size == 0:
            return 0.0, np.zeros(0, dtype=np.int64)
        best, nxt, slot = self._run(w)
        d = int(np.argmax(best))
        total = float(best[d])
        if total <= 0:
            return 0.0, np.zeros(0, dtype=np.int64)
        path = []
        j = 0
        while d >= 0:
            if w[d] != 0:
                path.append(d)
            d, j = int(nxt[d, j]), int(slot[d, j])
        return total, np.asarray(path, dtype=np.int64)
