"""State-estimation benchmark: the steady-state filter and smoother on the default bridge against the full
time-varying covariance filter (targets: >= 100x real time in-process; 1 h smoothed in <= 10 s, < 4 GB).

The default bridge (config/twin.yaml: 100 modes, the design storm's mean wind with its aeroelastic terms
and buffeting load model; 10 triaxial accelerometers + 3 GNSS receivers = 39 channels, 20 Hz; 300 states
``[q, q', p]``). The record is Gaussian noise of the channels' size: the cost of a step does not depend on
the values. Timed: the set-up (discretisation, Riccati, smoother gain), the batch filter over the record,
the streaming step the node runs (one sample per call), the RTS smoother over the record, and the baseline
(the covariance propagated every step, :class:`~skewwind_ros.estimation.kalman.CovarianceFilter`) on a short
stretch. Peak RSS from ``resource.getrusage`` (the whole process).
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from skewwind_ros.estimation import CovarianceFilter, SteadyStateFilter
from skewwind_ros.estimation.build import base_load_model, model_factory
from skewwind_ros.estimation.model import twin_parts
from skewwind_ros.twin import load_twin_config
from skewwind_ros.twin.layout import build_layout
from skewwind_ros.twin.structure_stage import StructureStage
from skewwind_ros.twin.wind_stage import storm_of

NOISE = {"accelerometer": 0.002, "gnss": 0.01}


def build(n_modes: int = 100):
    """The estimator model of the default twin config (``n_modes`` modes) and its set-up time [s]."""
    cfg = load_twin_config().replace(n_modes=int(n_modes))
    L = build_layout(cfg)
    parts = twin_parts(StructureStage(cfg, L))
    sensors = [s for s in L.bridge.sensors if s.kind in ("accelerometer", "gnss")]
    t0 = time.perf_counter()
    model = model_factory(parts, base_load_model(parts, storm_of(cfg, L)), sensors, cfg.dt, NOISE)(1.0)
    _ = model.discrete  # the discretisation is part of the set-up
    return model, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench estimation", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 modes, 10 min of record, 20 baseline steps")
    ap.add_argument("--modes", type=int, default=100, help="modes of the model")
    ap.add_argument("--hours", type=float, default=1.0, help="record length [h]")
    args = ap.parse_args(argv)
    hours = 1 / 6 if args.quick else args.hours
    model, t_model = build(20 if args.quick else args.modes)
    t0 = time.perf_counter()
    kf = SteadyStateFilter(model)
    J, _Ps = kf.smoother_gain
    t_gain = time.perf_counter() - t0
    n_t = int(round(hours * 3600 / model.dt))
    m = len(model.channels)
    y = np.random.default_rng(0).standard_normal((n_t, m)) * np.sqrt(model.R) * 50
    t0 = time.perf_counter()
    kf.filter(y)
    t_filter = time.perf_counter() - t0
    g, x = kf.gain, np.zeros(model.n)
    n_live = min(n_t, 4000)
    t0 = time.perf_counter()
    for k in range(n_live):  # what the node does per sample
        x = g.F @ x + g.K @ y[k]
    t_live = (time.perf_counter() - t0) / n_live
    t0 = time.perf_counter()
    kf.smooth(y)
    t_smooth = time.perf_counter() - t0
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux
    n_base = 20 if args.quick else 100
    cf = CovarianceFilter(model)
    t0 = time.perf_counter()
    cf.filter(y[:n_base])
    t_base = (time.perf_counter() - t0) / n_base
    per_step = t_filter / n_t
    load = os.getloadavg()[0]
    print(f"estimation (load average {load:.1f} on {os.cpu_count()} CPUs): default bridge, {model.nm} modes "
          f"({model.n} states), {m} channels at "
          f"{1 / model.dt:g} Hz, {hours:g} h = {n_t} steps")
    print(f"  set-up: model + discretisation {t_model:.2f} s, Riccati + smoother gain {t_gain:.2f} s "
          "(once per mean-wind state)")
    print(f"  filter (batch): {t_filter:.2f} s = {per_step * 1e6:.1f} us/step = "
          f"{hours * 3600 / t_filter:.0f}x real time (target >= 100x)")
    print(f"  filter (streaming, one sample per call): {t_live * 1e6:.1f} us/step = "
          f"{model.dt / t_live:.0f}x real time")
    print(f"  smoother (filter + RTS pass): {t_smooth:.2f} s for {hours:g} h (target <= 10 s for 1 h); "
          f"peak RSS {rss_gb:.2f} GB (target < 4 GB)")
    print(f"  baseline: time-varying covariance filter {t_base * 1e3:.1f} ms/step = "
          f"{model.dt / t_base:.1f}x real time; steady state is {t_base / per_step:.0f}x faster (batch), "
          f"{t_base / t_live:.0f}x (streaming); storing its covariances for {hours:g} h would take "
          f"{n_t * model.n**2 * 8 / 1e9:.0f} GB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
