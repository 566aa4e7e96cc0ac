"""A benchmark's whole-process figures: wall time, CPU time and peak RSS of a fresh interpreter, measured by
GNU time (``/usr/bin/time -v``), the issue's definition of memory."""

from __future__ import annotations

import os
from pathlib import Path
import re
import subprocess
import sys
import time

import numpy as np

__all__ = ["whole_process", "timed"]


def whole_process(module_args: list[str], env: dict[str, str] | None = None,
                  timeout_s: float = 600.0) -> tuple[float, float, float] | None:
    """(wall [s], CPU user+sys [s], peak RSS [MiB]) of ``python -m <module_args>`` under ``/usr/bin/time -v``.

    None when GNU time is not installed or the run failed (its output is printed then).
    """
    if not Path("/usr/bin/time").exists():
        return None
    p = subprocess.run(["/usr/bin/time", "-v", sys.executable, "-m", *module_args], capture_output=True,
                       text=True, env=dict(os.environ) if env is None else env, timeout=timeout_s)
    if p.returncode != 0:
        print(p.stdout + p.stderr)
        return None
    e = p.stderr
    m = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", e)
    wall = (float(m.group(1) or 0) * 3600 + float(m.group(2)) * 60 + float(m.group(3))) if m else float("nan")
    cpu = sum(float(x) for x in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", e))
    rss = float(re.search(r"Maximum resident set size \(kbytes\): (\d+)", e).group(1)) / 1024
    return wall, cpu, rss


def timed(fn, repeat: int):
    """(last result, median wall [s], median CPU [s] of this process) of ``repeat`` calls of ``fn()``."""
    ws, cs, out = [], [], None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        ws.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return out, float(np.median(ws)), float(np.median(cs))
