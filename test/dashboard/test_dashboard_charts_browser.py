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


def _open_page(procs, browser, spec: dict) -> None:
    """A dashboard node (any free port) and the contract publisher of ``spec``, both ready; the page open."""
    dash = procs(node_args("dashboard", "--port", "0"))
    url = re.search(r"http://\S+/", dash.wait_line("dashboard: serving")).group(0)
    procs(publisher_args(spec)).wait_line("contract_publisher: ready")
    browser.get(url)


@pytest.mark.ros
@pytest.mark.browser
@pytest.mark.timeout(300)
def test_history_charts_draw_the_feed_and_zoom(procs, browser):
    from selenium.webdriver.common.action_chains import ActionChains

    _open_page(procs, browser, SPEC)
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


PURPLE, BLACK = (0x6A, 0x1B, 0x9A), (0x22, 0x22, 0x22)
TREND = {"usable": True, "reason": "", "indicator": "damping", "method": "damping_line_u", "variable": "U",
         "degree": 1, "level": 0.95,
         "U_cr_mps": 50.0, "U_lo_mps": 44.0, "U_hi_mps": 58.0, "windows": 4, "U_data_max_mps": 30.0,
         "birge": 1.0, "U_mps": [12.0, 18.0, 24.0, 30.0], "y": [0.038, 0.032, 0.026, 0.02],
         "y_std": [0.002, 0.002, 0.002, 0.003], "coef": [0.05, -0.001], "notes": [],
         "U_cr_predicted_mps": 62.0, "direction_from_deg": 216.87}


@pytest.mark.ros
@pytest.mark.browser
@pytest.mark.timeout(300)
def test_estimate_and_damping_trend_panels_draw(procs, browser):
    spec = {**SPEC, "estimated": {"S1": 0.015}, "estimated_std": 0.003, "trend": TREND}
    _open_page(procs, browser, spec)
    _wait(browser, "const p = window.__skewwind, c = p.charts, h = p.history, t = p.trend; return c && h && "
                   "h.response && h.response.estimated && h.response.measured && c['chart-estimate'] && "
                   "c['chart-estimate'].points >= 40 && t && t.points === 4", timeout=120)
    h = browser.execute_script("return window.__skewwind.history")
    assert h["estimated_sensors"] == ["accelerometer/S1"]
    est = h["response"]["estimated"]
    vals = [v for v in est["mean"][0] if v is not None]
    assert vals and max(abs(abs(v) - 0.015) for v in vals) < 1e-9  # +-amp on each axis, as published
    assert all(s == pytest.approx(0.003) for s in est["std"][0] if s is not None)
    # the estimate (purple line and its +-2 sigma band) and the measured (red) on the estimate chart
    for c in (PURPLE, RED):
        assert browser.execute_script(_COUNT, "chart-estimate", list(c)) > 30, c
    # the trend: windows with error bars (dark), the fit (blue), measured U_cr + interval (orange),
    # predicted U_cr (green): each drawn
    for c in (BLACK, BLUE, ORANGE, GREEN):
        assert browser.execute_script(_COUNT, "chart-trend", list(c)) > 30, c
    t = browser.execute_script("return window.__skewwind.trend")
    assert t["curve"] > 50 and t["umax"] == pytest.approx(1.1 * 62.0)
    info = browser.execute_script("return document.getElementById('trend-info').textContent")
    assert "measured U_cr 50.0 m/s [44.0, 58.0] from 4 windows (damping_line_u); predicted 62.0 m/s" in info
    ARTIFACTS.mkdir(exist_ok=True)
    assert browser.save_screenshot(str(ARTIFACTS / "dashboard_estimate_trend.png"))
    browser.execute_script("document.getElementById('chart-estimate').scrollIntoView()")
    assert browser.save_screenshot(str(ARTIFACTS / "dashboard_estimate_chart.png"))
