"""The page's time-history charts in headless Debian chromium, fed by a real dashboard node and a real rclpy
publisher: every chart draws data (coloured canvas pixels of its series), predicted and measured response
both appear, and a mouse drag zooms all charts. Screenshot: test-artifacts/dashboard_charts.png."""

from __future__ import annotations

import re

from conftest import ARTIFACTS, node_args, publisher_args
import pytest
from test_dashboard_browser import _wait

SPEC = {
    "bridge_id": "charts", "gs_azimuth_deg": 30.0, "rate_hz": 20, "duration_s": 300,
    "wind": {"A1": [3.0, 4.0, 0.0], "A2": [0.0, -8.0, 0.5]}, "turb_mps": 0.5,
    "accel": {"S1": 0.01}, "measured_accel": {"S1": 0.02},
    "flutter": [{"after_s": 0, "level": 0, "margin": 2.2, "U_cr_mps": 55.0, "U_mean_mps": 25.0,
                 "direction_from_deg": 216.87, "message": "ok"}],
    "flutter_hz": 4.0,
}

# pixels of a chart's canvas close to a colour (the series' line or band), counted in the page
_COUNT = """
const cv = document.getElementById(arguments[0]), [r, g, b] = arguments[1];
const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
let n = 0;
for (let i = 0; i < d.length; i += 4)
  if (d[i + 3] > 200 && Math.abs(d[i] - r) < 40 && Math.abs(d[i + 1] - g) < 40
      && Math.abs(d[i + 2] - b) < 40) n++;
return n;
"""
BLUE, ORANGE, GREEN, RED = (0x15, 0x65, 0xC0), (0xEF, 0x6C, 0x00), (0x2E, 0x7D, 0x32), (0xC6, 0x28, 0x28)


@pytest.mark.ros
@pytest.mark.browser
@pytest.mark.timeout(300)
def test_history_charts_draw_the_feed_and_zoom(procs, browser):
    from selenium.webdriver.common.action_chains import ActionChains

    dash = procs(node_args("dashboard", "--port", "0"))
    url = re.search(r"http://\S+/", dash.wait_line("dashboard: serving")).group(0)
    procs(publisher_args(SPEC)).wait_line("contract_publisher: ready")
    browser.get(url)
    # enough history for lines: 5 s of samples on every chart (points counted by the page as it draws)
    _wait(browser, "const c = window.__skewwind.charts, h = window.__skewwind.history; return c && h && "
                   "h.response && h.response.measured && "
                   "['chart-wind-speed', 'chart-wind-dir', 'chart-response', 'chart-margin']"
                   ".every(k => c[k] && c[k].points >= 20) && h.wind.A1.t.length >= 60", timeout=120)
    h = browser.execute_script("return window.__skewwind.history")
    assert sorted(h["wind"]) == ["A1", "A2"] and h["sensors"] == ["accelerometer/S1"]
    # the drawn pixels: both anemometers (blue, orange) on speed and direction, predicted (blue) and
    # measured (red) response, the margin line (green)
    for cv, colours in (("chart-wind-speed", (BLUE, ORANGE)), ("chart-wind-dir", (BLUE, ORANGE)),
                        ("chart-response", (BLUE, RED)), ("chart-margin", (GREEN,))):
        for c in colours:
            assert browser.execute_script(_COUNT, cv, list(c)) > 30, (cv, c)
    # wind speeds drawn in range: A1 at 5 m/s, A2 at 8 m/s (+-0.5 turbulence), so the axis spans 4.5..8.5
    c = browser.execute_script("return window.__skewwind.charts['chart-wind-speed']")
    assert 4.0 < c["lo"] < 4.5 and 8.5 < c["hi"] < 9.0
    # a drag across the middle of the response chart zooms every chart to that range
    cv = browser.find_element("id", "chart-response")
    before = browser.execute_script("return window.__skewwind.charts['chart-response']")
    n0 = browser.execute_script("return window.__skewwind.historyFetches")
    w = cv.size["width"]
    ActionChains(browser).move_to_element_with_offset(cv, int(-w * 0.05), 0).click_and_hold() \
        .move_by_offset(int(w * 0.2), 0).release().perform()
    _wait(browser, f"return window.__skewwind.historyFetches > {n0} && "
                   "(c => c.t1 - c.t0)(window.__skewwind.charts['chart-response'])"
                   f" < {0.5 * (before['t1'] - before['t0'])}")
    zoomed = browser.execute_script("return window.__skewwind.charts")
    span = zoomed["chart-response"]["t1"] - zoomed["chart-response"]["t0"]
    assert span < 0.5 * (before["t1"] - before["t0"])
    assert all(zoomed[k]["t1"] - zoomed[k]["t0"] == pytest.approx(span) for k in zoomed)
    assert all(zoomed[k]["points"] > 0 for k in zoomed), zoomed  # the zoomed range has data (finer view)
    assert "zoomed" in browser.execute_script("return document.getElementById('hist-info').textContent")
    ARTIFACTS.mkdir(exist_ok=True)
    assert browser.save_screenshot(str(ARTIFACTS / "dashboard_charts.png"))
