"""The dashboard page in a real headless browser (Debian chromium + chromedriver via selenium), fed by a real
dashboard node subscribed to a real rclpy publisher of the contract topics. Assertions are on what the page
SHOWS; a screenshot is kept in test-artifacts/dashboard_browser.png."""

from __future__ import annotations

import math
import re
import time

from conftest import ARTIFACTS, node_args, publisher_args
import numpy as np
import pytest

from skewwind_ros.contract import sensor_topic
from skewwind_ros.theory.frames import T_EnuGs

SPEC = {
    "bridge_id": "bergsoysund", "gs_azimuth_deg": 30.0, "rate_hz": 20, "duration_s": 120,
    "wind": {"A1": [3.0, 4.0, 0.0], "A2": [0.0, -8.0, 0.5]}, "turb_mps": 0.5,
    "accel": {"S1": 0.01, "S2": 0.03}, "measured_accel": {"S1": 0.02},
    "polar": {"n": 36, "U0": 60.0, "U1": 20.0},
    "flutter": [{"after_s": 0, "level": 0, "margin": 2.2, "U_cr_mps": 55.0, "U_mean_mps": 25.0,
                 "direction_from_deg": 216.87, "message": "ok", "f_cr_hz": 0.31,
                 "critical_damping_ratio": 0.004},
                {"after_s": 2.0, "level": 1, "margin": 1.31, "U_cr_mps": 55.0, "U_mean_mps": 42.0,
                 "direction_from_deg": 216.87, "message": "margin low", "f_cr_hz": 0.31,
                 "critical_damping_ratio": 0.004},
                {"after_s": 6.0, "level": 2, "margin": 0.96, "U_cr_mps": 55.0, "U_mean_mps": 57.0,
                 "direction_from_deg": 216.87, "message": "flutter speed exceeded", "f_cr_hz": 0.31,
                 "critical_damping_ratio": -0.001}],
    "flutter_hz": 4.0,
    "health": [{"after_s": 1.0, "name": "skewwind/structure/step", "level": 1, "message": "step late"}],
    "nan_wind_once": "A1", "nan_wind_tick": 50,
}
AMBER = "rgb(249, 168, 37)"
RED = "rgb(198, 40, 40)"


def _wait(drv, js: str, timeout: float = 60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = drv.execute_script(js)
        if v:
            return v
        time.sleep(0.1)
    page = drv.execute_script("return document.body.innerText")
    raise AssertionError(f"page condition not met: {js}\n{page}")


def _text(drv, css: str) -> str:
    # read in one script call: the page re-renders its tables on every event (elements are replaced)
    return drv.execute_script(f"const e = document.querySelector({css!r}); return e ? e.textContent : null")


def _attr(drv, css: str, name: str) -> str:
    return drv.execute_script(f"return document.querySelector({css!r}).getAttribute({name!r})")


def _bg(drv, css: str) -> str:
    return drv.execute_script(f"return getComputedStyle(document.querySelector({css!r})).backgroundColor")


@pytest.mark.ros
@pytest.mark.browser
@pytest.mark.timeout(300)
def test_dashboard_page_shows_the_twin(procs, browser, tmp_path):
    dash = procs(node_args("dashboard", "--port", "0"))
    url = re.search(r"http://\S+/", dash.wait_line("dashboard: serving")).group(0)
    # the ERROR step comes when this test has seen the WARN one (a file it creates), not at a wall-clock
    # time: a loaded machine may take longer than any fixed time to load the page
    go_error = tmp_path / "go_error"
    spec = {**SPEC, "flutter": [*SPEC["flutter"][:2], {**SPEC["flutter"][2], "after_file": str(go_error)}]}
    procs(publisher_args(spec)).wait_line("contract_publisher: ready")
    browser.get(url)
    # -- WARN: amber gauge, amber alarm in the strip
    _wait(browser, "return document.getElementById('flutter-gauge').dataset.level === 'warn'")
    assert _bg(browser, "#flutter-gauge") == AMBER
    assert _text(browser, "#flutter-margin") == "1.31"  # U_cr / U_mean = 55 / 42
    assert _text(browser, "#flutter-U-cr") == "55.0"
    _wait(browser, "const w = window.__skewwind.snapshot.wind.A1; return w && w.n >= 40 && "
                   "Object.keys(window.__skewwind.snapshot.rejected).length > 0")
    # -- wind table: mean speed 5, direction from 216.87 deg, I_u = 0.5 / 5
    assert float(_text(browser, "#wind-A1 .w-umean")) == pytest.approx(5.0, abs=0.03)
    assert _text(browser, "#wind-A1 .w-meandir") == "216.9"
    assert float(_text(browser, "#wind-A1 .w-iu")) == pytest.approx(0.100, abs=0.002)
    assert _text(browser, "#wind-A2 .w-meandir") == "0.0"
    # alternating +-0.5 m/s about 8: the mean of n >= 30 samples is within 0.5 / 30 of 8
    assert float(_text(browser, "#wind-A2 .w-umean")) == pytest.approx(8.0, abs=0.5 / 30 + 0.005)
    # -- response table: predicted vs measured standard deviations
    assert _text(browser, "#resp-accelerometer-S1 .r-px") == "0.0100"
    assert _text(browser, "#resp-accelerometer-S1 .r-mz") == "0.0200"
    assert _text(browser, "#resp-accelerometer-S2 .r-py") == "0.0300"
    assert _text(browser, "#resp-accelerometer-S2 .r-mx") == "-"
    # -- polar: 36 directions, marker at the flutter monitor's direction, U_cr there
    assert len(_attr(browser, "#polar-3d", "points").split()) == 36
    assert float(_attr(browser, "#polar-marker", "data-direction-deg")) == pytest.approx(216.87)
    a = math.radians(216.87)
    assert float(_attr(browser, "#polar-marker", "x2")) == pytest.approx(110 * math.sin(a), abs=0.02)  # SW
    assert float(_attr(browser, "#polar-marker", "y2")) == pytest.approx(-110 * math.cos(a), abs=0.02)
    beta_G = math.radians(30.0 + 90.0 - 216.87)  # U_cr_3d = 60 + 20 cos(beta_G), linear interpolation
    assert float(_text(browser, "#polar-ucr-current")) == pytest.approx(60 + 20 * math.cos(beta_G), abs=0.3)
    # -- input problems are shown, not hidden
    assert f"{sensor_topic('anemometer', 'A1')}: 1 rejected" in _text(browser, "#rejected")
    assert _text(browser, "#bridge-id") == "bergsoysund"
    # -- ERROR: red gauge; the strip lists ERROR, WARN and the node health warning, newest first
    go_error.touch()
    _wait(browser, "return document.getElementById('flutter-gauge').dataset.level === 'error'")
    assert _bg(browser, "#flutter-gauge") == RED
    texts = browser.execute_script(
        "return [...document.querySelectorAll('#alarms li')].map(e => e.textContent)")
    assert "ERROR" in texts[0] and "flutter speed exceeded" in texts[0]
    assert any("skewwind/flutter WARN" in t for t in texts)
    assert any("skewwind/structure/step WARN" in t for t in texts)
    assert _bg(browser, "#alarms li:first-child") == RED
    # -- plan view: the curved girder and every sensor of the description, at its east/north position
    assert len(_attr(browser, "#plan-girder", "points").split()) == 51
    kinds = browser.execute_script(
        "return [...document.querySelectorAll('#plan g')].map(g => g.id + ':' + g.dataset.kind)")
    assert sorted(kinds) == ["plan-A1:anemometer", "plan-A2:anemometer", "plan-S1:accelerometer",
                             "plan-S2:accelerometer"]
    assert _attr(browser, "#plan-A1", "data-direction-deg") == "217"
    T = T_EnuGs(np.deg2rad(30.0))  # the theory's Gs -> ENU rotation: an independent check of the placement
    length, radius = 1000.0, 2000.0
    s_a2 = 1.5 * length / 4  # second of four sensors spread evenly along the girder
    xyz = np.array([radius * math.sin(s_a2 / radius), radius * (1 - math.cos(s_a2 / radius)), 8.0])
    e, n = (T @ xyz)[:2]
    tx, ty = map(float, re.match(r"translate\(([-\d.]+),([-\d.]+)\)",
                                 _attr(browser, "#plan-A2", "transform")).groups())
    assert (tx, ty) == (pytest.approx(e, abs=0.01), pytest.approx(-n, abs=0.01))
    assert browser.execute_script("return window.__skewwind.events") > 10
    ARTIFACTS.mkdir(exist_ok=True)
    assert browser.save_screenshot(str(ARTIFACTS / "dashboard_browser.png"))
