"""A progress line for work that reports nothing until it ends (a solve):
a tqdm bar over the wall-clock seconds of its time limit, ticked by a
daemon thread."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from tqdm.auto import tqdm

__all__ = ["clock_bar"]


@contextmanager
def clock_bar(desc: str, limit: float | None, *,
              enabled: bool = True, tick: float = 0.5) -> Iterator[None]:
    """Show elapsed wall-clock seconds against ``limit`` while the block
    runs.

    Parameters
    ----------
    desc
        The bar's label.
    limit
        The work's time limit, s (None or infinite: a counter without a
        total).
    enabled
        False: no bar at all (``--quiet``). When stderr is not a terminal
        tqdm shows nothing either, so logs and pipes stay clean.
    tick
        Seconds between updates.
    """
    if not enabled:
        yield
        return
    total = None if limit is None or not math.isfinite(limit) else limit
    bar = tqdm(total=total, desc=desc, unit="s", disable=None,
               bar_format="{desc}: {n:.0f}/{total_fmt} s |{bar}| "
               if total is not None else "{desc}: {n:.0f} s")
    stop = threading.Event()
    t0 = time.perf_counter()

    def run() -> None:
        # the work may overrun its limit a little: the bar stops at full
        while not stop.wait(tick):
            now = time.perf_counter() - t0
            bar.n = min(now, total) if total is not None else now
            bar.refresh()

    thread = threading.Thread(target=run, daemon=True,
                              name="tasking-opt-clock-bar")
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        bar.close()
