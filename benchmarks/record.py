"""What every benchmark writes beside its figures: the machine, the
package versions, the date and the command, in one JSON file."""

from __future__ import annotations

import json
import os
import platform
import sys
from datetime import date
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("numpy", "scipy", "networkx", "highspy", "ortools", "pyomo",
            "cvxpy", "numba", "tasking_opt")


def machine() -> dict[str, Any]:
    """CPU, cores, memory and OS of this machine (from /proc)."""
    cpu = "-"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        mem = Path("/proc/meminfo").read_text().split()[1]
        mem_gib = round(int(mem) / 2**20)
    except OSError:
        mem_gib = None
    return {"cores": os.cpu_count(), "memory_gib": mem_gib, "cpu": cpu,
            "os": f"{platform.system()} {platform.release()}",
            "load_average_at_start": [round(x, 2) for x in os.getloadavg()]}


def versions() -> dict[str, str]:
    """Python and the packages the solvers use."""
    out = {"python": platform.python_version()}
    for pkg in PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "-"
    return out


def header(benchmark: str) -> dict[str, Any]:
    """The record's fixed part, taken when the run starts."""
    return {"benchmark": benchmark,
            "command": "python " + " ".join(sys.argv),
            "machine": machine(), "versions": versions(),
            "date": date.today().isoformat()}


def write(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` as JSON to ``path`` (a temporary file, renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n")
    tmp.replace(path)
