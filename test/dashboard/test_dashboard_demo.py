"""``skewwind dashboard demo``: its flutter panel agrees with its wind table and the twin's margin definition,
and Ctrl-C ends it cleanly (no traceback, the child publisher stopped)."""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time

from conftest import get_json
import numpy as np
import pytest

from skewwind_ros.cli.dashboard import demo_spec
from skewwind_ros.dashboard.state import DashboardState, direction_from_deg_of_beta_G, polar_at
from skewwind_ros.twin.config import FlutterConfig


def _fed_state(spec: dict, n: int = 200) -> DashboardState:
    """A state fed as the demo publisher feeds the page: the mean +- turb along the mean wind, n samples."""
    st = DashboardState(window_s=600.0)
    for sid, v in spec["wind"].items():
        v = np.asarray(v, float)
        e = np.array([v[0], v[1], 0.0]) / math.hypot(v[0], v[1])
        for k in range(n):
            st.add_wind(sid, 0.1 * k, v + (1 if k % 2 == 0 else -1) * spec["turb_mps"] * e)
    p = spec["polar"]
    beta = np.linspace(-np.pi, np.pi, p["n"], endpoint=False)
    u3 = p["U0"] + p["U1"] * np.cos(beta)
    st.set_polar(0.0, beta, u3, 1.1 * u3)
    return st


def test_demo_flutter_panel_agrees_with_its_wind_table_and_the_twin_margin():
    spec = demo_spec()
    (f,) = spec["flutter"]
    snap = _fed_state(spec).snapshot()
    # U_mean: the mean of the wind table's U_mean column
    U = np.mean([w["U_mean_mps"] for w in snap["wind"].values()])
    assert f["U_mean_mps"] == pytest.approx(U, abs=1e-3)
    # margin = U_cr / U_mean (flutter.margin's lambda_cr, the twin's FlutterStage), not U_cr / U - 1
    assert f["margin"] == pytest.approx(f["U_cr_mps"] / f["U_mean_mps"], rel=1e-3)
    # U_cr: the polar the page draws, at the status's direction (the page interpolates linearly over 5 deg)
    pol = snap["polar"]
    dirs = direction_from_deg_of_beta_G(np.radians(pol["beta_G_deg"]), spec["gs_azimuth_deg"])
    U_cr_page = polar_at(dirs, pol["U_cr_3d_mps"], f["direction_from_deg"])
    assert f["U_cr_mps"] == pytest.approx(U_cr_page, abs=0.1)
    # the direction: that of the mean wind vector the table shows
    dirs = [w["mean_direction_from_deg"] for w in snap["wind"].values()]
    assert f["direction_from_deg"] == pytest.approx(np.mean(dirs), abs=1.0)
    fc = FlutterConfig()
    want = 2 if f["margin"] < fc.error_margin else 1 if f["margin"] < fc.warn_margin else 0
    assert f["level"] == want


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _gone(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] == "Z"


@pytest.mark.ros
@pytest.mark.timeout(240)
@pytest.mark.parametrize("when", ["starting", "running"])
def test_ctrl_c_ends_the_demo_without_a_traceback(ros_env, when):
    """``starting``: Ctrl-C while the publisher still imports (the old demo printed its traceback);
    ``running``: once the page shows the feed."""
    # the demo in a process group of its own, as in a terminal; SIGINT goes to the whole group (Ctrl-C)
    p = subprocess.Popen([sys.executable, "-m", "skewwind_ros.cli.main", "dashboard", "demo", "--port", "0"],
                         env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    err: list[str] = []
    threading.Thread(target=lambda: err.extend(p.stderr), daemon=True).start()
    kids: list[int] = []
    try:
        line = p.stdout.readline()
        while line and "dashboard: serving" not in line:
            line = p.stdout.readline()
        url = re.search(r"http://\S+/", line).group(0)
        end = time.monotonic() + 120
        while when == "running" and time.monotonic() < end:  # the publisher's feed reaches the page
            s = get_json(url + "state.json")
            if s["flutter"] and s["wind"]:
                break
            time.sleep(0.2)
        else:
            assert when == "starting", f"the demo feed did not reach the page: {s}"
        kids = _children(p.pid)
        assert kids, "the demo's publisher process was not found"
        os.killpg(p.pid, signal.SIGINT)
        rc = p.wait(timeout=60)
        time.sleep(0.2)  # the stderr reader thread drains the closed pipe
        text = "".join(err)
        assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
        assert rc == 0, text
        assert all(_gone(k) for k in kids), f"publisher {kids} still running after the demo ended"
    finally:
        for pid in [p.pid, *kids]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        p.wait(timeout=10)
