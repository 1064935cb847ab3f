"""The paper's published numbers, to print and plot beside ours.

Eddy & Kochenderfer, "Satellite Image Tasking Under Orbit Prediction
Uncertainty". Values are as given in the paper's tables; figure values were
read off its plots (so they carry a few percent of reading error).
"""

from __future__ import annotations

__all__ = [
    "FIGURE1_SD_24H",
    "FIGURE2_RATIO_24H",
    "MEAN_WINDOW_DURATION",
    "NOMINAL_600",
    "TABLE34",
    "TARGETS_WITH_WINDOW_600",
]

#: Tables 3-4: (targets, sigma m) -> planner -> (runtime s, mean, sd) of the
#: realised reward on 100 evaluation trajectories; None where the paper has
#: no number (its MILP did not finish in 12 h at 1200 targets).
TABLE34: dict[tuple[int, int], dict[str, tuple[float, float, float] | None]] = {
    (600, 1000): {
        "graph": (238.0, 386.0, 181.0),
        "milp": (130.0, 384.0, 162.0),
        "mdp": (77.0, 382.0, 111.0),
    },
    (1200, 1000): {
        "graph": (34377.0, 728.0, 282.0),
        "milp": None,
        "mdp": (390.0, 657.0, 154.0),
    },
}

#: Nominal (no orbit error) reward of each planner, 600 targets.
NOMINAL_600 = {"graph": 546.0, "milp": 552.0, "mdp": 489.0}

#: Targets of the 600 that had any window in 24 h.
TARGETS_WITH_WINDOW_600 = 552

#: Figure 1, sd of window start time after 24 h (s), by position sigma (m).
FIGURE1_SD_24H = {1: 0.07, 100: 2.8, 1000: 22.0, 5000: 76.0}

#: Figure 2, that sd over the mean window duration after 24 h.
FIGURE2_RATIO_24H = {1000: 0.15, 5000: 0.51}

#: Mean window duration at 550 km, s.
MEAN_WINDOW_DURATION = 180.0
