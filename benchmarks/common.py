"""What every benchmark of `make bench` shares: the clock, the machine line, the verdicts and
where the figures are written."""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

# CPU time of this process (one thread): the machine is shared, and wall time would also count
# its neighbours' work; on an idle machine the two agree
cpu_clock = time.process_time


def machine(extra: str = "") -> str:
    """The processor, the cores, the load average now (1, 5, 15 min) and Python's version."""
    try:
        name = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                    if line.startswith("model name"))
    except (OSError, StopIteration):
        name = platform.processor() or platform.machine()
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    return (f"{name}, {platform.system()} {platform.release()}, {os.cpu_count()} cores, load average {load} "
            f"(1, 5, 15 min), Python {sys.version.split()[0]}" + (f", {extra}" if extra else ""))


def verdict(ok: bool) -> str:
    return "met" if ok else "MISSED"


def write_results(name: str, results: dict) -> None:
    """`results` as out/`name` (outside git), said in one line."""
    out = Path("out") / name
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2, default=lambda x: x.item()))  # numpy scalars as numbers
    print(f"wrote {out}")
