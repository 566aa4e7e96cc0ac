"""Live web dashboard: serve it (ROS or zenoh source), run a demo feed, or write a Foxglove layout."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np

from skewwind_ros.cli._args import Parser, number, report
from skewwind_ros.dashboard.foxglove import layout_json
from skewwind_ros.dashboard.stats import direction_from_deg
from skewwind_ros.nodes.dashboard import main as dashboard_main
from skewwind_ros.twin.config import FlutterConfig
from skewwind_ros.wind.directions import beta_G_from_meteo

USAGE = """usage: skewwind dashboard [serve options]          (same options as the `dashboard` node)
       skewwind dashboard demo [--port N]               (page fed by a built-in contract-topic publisher)
       skewwind dashboard foxglove-layout [--bridge BRIDGE.yaml] [-o OUT.json]

Serve options: --config config/dashboard.yaml --host IP --port N --source ros|zenoh --bridge-id ID
--connect tcp/HOST:PORT --window-s S (docs/dashboard.md)."""

#: The demo's feed (contract_publisher spec) without its flutter status, which :func:`demo_spec` derives: a
#: storm of ~39 m/s from the south-west over a bridge whose U_cr there is ~60 m/s (margin ~1.5).
DEMO_FEED = {
    "bridge_id": "demo", "gs_azimuth_deg": 30.0, "rate_hz": 10, "duration_s": 86400,
    "wind": {"W1": [24.0, 32.0, 0.0], "W2": [22.0, 34.0, 0.3], "W3": [20.0, 30.0, -0.2]}, "turb_mps": 4.0,
    "accel": {"A1W": 0.02, "A1E": 0.025, "A4": 0.01}, "measured_accel": {"A1W": 0.022, "A1E": 0.02},
    "gnss": {"G1": 0.3}, "polar": {"n": 72, "U0": 62.0, "U1": 18.0},
}


def demo_status(feed: dict, flutter: FlutterConfig | None = None) -> dict:
    """The flutter status the demo feed implies, with the twin's definitions (one definition everywhere).

    * ``U_mean_mps``: the mean over the anemometers of the mean horizontal speed ``|(m_E, m_N)|``, the U_mean
      column of the dashboard's wind table (the feed's turbulence alternates about the mean, so the window
      mean is the feed's mean vector);
    * ``direction_from_deg``: the meteorological direction FROM of the mean of the anemometers' mean vectors;
    * ``U_cr_mps``: the feed's polar at that direction, ``U0 + U1 cos(beta_G)`` with beta_G of the direction
      (paper eq. 10, :func:`~skewwind_ros.wind.directions.beta_G_from_meteo`);
    * ``margin = U_cr / U_mean`` (``lambda_cr`` of :mod:`skewwind_ros.flutter.margin`, the twin's
      :class:`~skewwind_ros.twin.flutter_stage.FlutterStage`), the level from the twin's thresholds.
    """
    flutter = FlutterConfig() if flutter is None else flutter
    v = np.array(list(feed["wind"].values()), float)
    U = float(np.mean(np.hypot(v[:, 0], v[:, 1])))
    m = v.mean(axis=0)
    d_from = direction_from_deg(m[0], m[1])
    beta = float(beta_G_from_meteo(math.radians(d_from), math.radians(feed["gs_azimuth_deg"])))
    U_cr = feed["polar"]["U0"] + feed["polar"]["U1"] * math.cos(beta)
    margin = U_cr / U
    if margin < flutter.error_margin:
        level, msg = 2, f"demo: flutter margin {margin:.2f} below {flutter.error_margin}"
    elif margin < flutter.warn_margin:
        level, msg = 1, f"demo: flutter margin {margin:.2f} below {flutter.warn_margin}"
    else:
        level, msg = 0, f"demo: flutter margin {margin:.2f}"
    return {"after_s": 0, "level": level, "margin": round(margin, 4), "U_cr_mps": round(U_cr, 3),
            "U_mean_mps": round(U, 3), "direction_from_deg": round(d_from, 2),
            "critical_damping_ratio": 0.004, "f_cr_hz": 0.31, "message": msg}


def demo_spec() -> dict:
    """The contract_publisher spec of ``skewwind dashboard demo``: :data:`DEMO_FEED` + :func:`demo_status`."""
    return {**DEMO_FEED, "flutter": [demo_status(DEMO_FEED)]}


def _demo(argv: list[str]) -> int:
    ap = Parser(prog="skewwind dashboard demo")
    ap.add_argument("--port", type=number(int, ge=0, le=65535), default=8090)
    a = ap.parse_args(argv)
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    # the publisher runs in a session of its own: Ctrl-C in the terminal reaches only this process, which
    # stops the dashboard and then the publisher (SIGTERM), so neither prints a traceback
    pub = subprocess.Popen([sys.executable, "-m", "skewwind_ros.dashboard.contract_publisher", "--spec",
                            json.dumps(demo_spec())], env=env, start_new_session=True)
    try:
        return dashboard_main(["--port", str(a.port)])
    except KeyboardInterrupt:  # Ctrl-C before the dashboard installed its handlers (start-up): the same end
        return 0
    finally:
        pub.terminate()
        try:
            pub.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pub.kill()
            pub.wait(timeout=5)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0
    if argv and argv[0] == "demo":
        return _demo(argv[1:])
    if argv and argv[0] == "foxglove-layout":
        ap = Parser(prog="skewwind dashboard foxglove-layout")
        default = os.path.join("config", "bridges", "bjornafjorden_curved_5km.yaml")
        ap.add_argument("--bridge", default=default,
                        help="bridge YAML whose sensors: list names the topics")
        ap.add_argument("-o", "--output", help="write here (default: stdout)")
        a = ap.parse_args(argv[1:])
        try:
            text = layout_json(a.bridge)
        except (OSError, ValueError) as exc:
            return report("skewwind dashboard foxglove-layout", exc)
        if a.output:
            with open(a.output, "w", encoding="utf-8") as f:
                f.write(text)
        else:
            sys.stdout.write(text)
        return 0

    return dashboard_main(argv[1:] if argv and argv[0] == "serve" else argv)
