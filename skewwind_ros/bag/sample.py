"""The project's sample bag: a synthetic "measurement" of the default bridge with known parameters and noise.

The in-process twin (:class:`skewwind_ros.twin.Twin`, config/twin.yaml: the default bridge in its design
storm, seed ``seed``) runs ``spinup_s`` of spin-up and then ``duration_s`` that are written to the bag. The
"measured" topics are the twin's own samples plus independent Gaussian sensor noise of known standard
deviation (``noise``); the noise-free twin outputs are recorded beside them as the predicted topics, so a
validation of the bag has a known answer (docs/bag.md, bags/README.md):

* ``std_ratio`` (predicted / measured) = ``s / sqrt(s^2 + n^2)`` per channel (s = predicted std,
  n = noise std);
* coherence between measured and predicted = ``S / (S + N)`` per frequency (S, N the two PSDs);
* natural frequencies identified from the measured accelerations = the model's (within the resolution).

Topics (docs/topics.md): ``/skewwind/bridge/description`` (latched), ``/skewwind/anemometer/<id>``,
``/skewwind/accelerometer/<id>``, ``/skewwind/gnss/<id>``, ``/skewwind/predicted/accelerometer/<id>``,
``/skewwind/predicted/gnss/<id>``; all at ``rate_hz`` (the twin's rate decimated by an integer factor; the
samples are the twin's, not averaged), stamped from ``start_utc``.

Public names: :func:`generate_sample_bag`, :data:`DEFAULT_NOISE`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import datetime as _dt
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.serialization import serialize_message

from skewwind_ros import msgs
from skewwind_ros.bag import tf_static
from skewwind_ros.bag.metadata import config_label, provenance
from skewwind_ros.bag.writer import BagWriter
from skewwind_ros.contract import DESCRIPTION_TOPIC, TF_STATIC_TOPIC, sensor_topic
from skewwind_ros.twin import Twin, description, load_twin_config
from skewwind_ros.twin.config import default_config_path
from skewwind_ros.twin.structure_stage import modal_of

__all__ = ["generate_sample_bag", "DEFAULT_NOISE"]

#: Sensor noise standard deviations: accelerometer [m/s^2], anemometer [m/s], gnss [m].
DEFAULT_NOISE: dict[str, float] = {"accelerometer": 0.002, "anemometer": 0.1, "gnss": 0.01}


def _add_topics(w: BagWriter, L: Any) -> dict[str, int]:
    """Channels of the sample bag: ``a/<id>`` anemometers, ``m/<id>`` measured and ``p/<id>`` predicted
    response sensors."""
    ch: dict[str, int] = {}
    for a in L.anemometers:
        ch[f"a/{a.id}"] = w.add_topic(sensor_topic("anemometer", a.id), "geometry_msgs/msg/Vector3Stamped")
    for s in L.sensors:
        if s.kind == "accelerometer":
            ch[f"m/{s.id}"] = w.add_topic(sensor_topic(s.kind, s.id), "sensor_msgs/msg/Imu")
            ch[f"p/{s.id}"] = w.add_topic(sensor_topic(s.kind, s.id, predicted=True), "sensor_msgs/msg/Imu")
        elif s.kind == "gnss":
            ch[f"m/{s.id}"] = w.add_topic(sensor_topic(s.kind, s.id), "geometry_msgs/msg/PointStamped")
            ch[f"p/{s.id}"] = w.add_topic(sensor_topic(s.kind, s.id, predicted=True),
                                          "geometry_msgs/msg/PointStamped")
    return ch


def _write_sample(w: BagWriter, ch: Mapping[str, int], L: Any, anem: np.ndarray, outp: Any, i: int, t: int,
                  rng: np.random.Generator, nz: Mapping[str, float]) -> None:
    """One sample time ``t`` [ns]: anemometers + noise, and per response sensor the prediction (row ``i``
    of the twin's outputs) and the measurement (prediction + noise). The noise draws keep this order."""
    for j, a in enumerate(L.anemometers):
        v = anem[j] + rng.normal(0.0, nz["anemometer"], 3)
        w.write(ch[f"a/{a.id}"], serialize_message(msgs.vector3_stamped(v, t, "enu")), t)
    for j, s in enumerate(L.sensors):
        if s.kind == "accelerometer":
            a_true = outp.sensor_accel_local[i, j]
            w.write(ch[f"p/{s.id}"], serialize_message(msgs.imu_from_accel(a_true, t, s.id)), t)
            a_meas = a_true + rng.normal(0.0, nz["accelerometer"], 3)
            w.write(ch[f"m/{s.id}"], serialize_message(msgs.imu_from_accel(a_meas, t, s.id)), t)
        elif s.kind == "gnss":
            d_true = outp.sensors[i, j, 3:]
            w.write(ch[f"p/{s.id}"], serialize_message(msgs.point_stamped(d_true, t, "bridge")), t)
            d_meas = d_true + rng.normal(0.0, nz["gnss"], 3)
            w.write(ch[f"m/{s.id}"], serialize_message(msgs.point_stamped(d_meas, t, "bridge")), t)


def generate_sample_bag(out: str | os.PathLike[str], *, config: str | os.PathLike[str] | None = None,
                        duration_s: float = 600.0, spinup_s: float | None = None, rate_hz: float = 5.0,
                        seed: int = 1, noise: Mapping[str, float] | None = None,
                        start_utc: str = "2026-01-01T00:00:00Z", overwrite: bool = False,
                        progress: Callable[[int, int], None] | None = None,
                        zstd_level: int = 19) -> dict[str, Any]:
    """Run the twin and write the sample bag (see module docstring); returns the parameters written.

    Parameters
    ----------
    out : path
        Bag folder to create.
    config : path, optional
        Twin config YAML (default config/twin.yaml).
    duration_s : float
        Recorded duration after spin-up [s].
    spinup_s : float, optional
        Spin-up [s] (default: the config's).
    rate_hz : float
        Sample rate of the bag [Hz]; the twin's rate must be an integer multiple of it.
    seed : int
        Seed of the turbulence and of the sensor noise.
    noise : mapping, optional
        Noise standard deviations per sensor kind (default :data:`DEFAULT_NOISE`).
    zstd_level : int
        zstd level of the chunks (1..22). The default 19 keeps the shipped bag small enough to commit and
        costs most of the writing time (~3.7 CPU s per 4 MiB chunk); the messages are the same bytes at any
        level, so a bag that is only read back (a test's, a benchmark's) can take a fast level such as 3.
    """
    cfg_path = Path(config) if config is not None else default_config_path()
    cfg = load_twin_config(cfg_path)
    cfg = cfg.replace(seed=int(seed), duration=float(duration_s),
                      **({} if spinup_s is None else {"spinup": float(spinup_s)}))
    fs_twin = 1.0 / cfg.dt
    dec = fs_twin / rate_hz
    if rate_hz <= 0 or abs(dec - round(dec)) > 1e-9:
        raise ValueError(f"rate_hz={rate_hz} must divide the twin's rate {fs_twin:g} Hz by an integer")
    dec = int(round(dec))
    nz = {**DEFAULT_NOISE, **dict(noise or {})}
    for k, v in nz.items():
        if not v >= 0:
            raise ValueError(f"noise[{k!r}] must be a non-negative standard deviation, got {v}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    twin = Twin(cfg, with_flutter=False)
    L = twin.layout
    t_start = _dt.datetime.fromisoformat(start_utc.replace("Z", "+00:00"))
    t0_ns = int(round(t_start.timestamp())) * 1_000_000_000
    n_spin, n_total = cfg.n_spinup, cfg.n_steps
    params = {
        # the config by its share-relative path (and hash below), never this machine's absolute path
        "twin_config": config_label(cfg_path), "bridge_id": L.bridge.id, "seed": int(seed),
        "duration_s": duration_s,
        "spinup_s": cfg.spinup, "twin_rate_hz": fs_twin, "rate_hz": rate_hz, "noise_std": nz,
        "start_utc": start_utc, "aero_mode": cfg.aero.mode, "aero_model": cfg.aero.model,
        "wind": cfg.wind,
        "model_frequencies_hz": [float(f) for f in modal_of(cfg).freqs_hz],
    }
    prov = provenance(config=cfg_path.read_text(), seed=seed, bridge_id=L.bridge.id,
                      generator="skewwind sample_bag", sample_parameters=params)
    # small enough to commit: big chunks, strong zstd by default (message indexes stay: the rosbags reader
    # needs them)
    w = BagWriter(out, metadata=prov, overwrite=overwrite, chunk_interval_s=None, chunk_size=4 << 20,
                  zstd_level=zstd_level)
    desc = description(cfg, L)
    desc["synthetic"] = {"noise_std": nz, "seed": int(seed), "note": "measured = twin + Gaussian noise"}
    w.add_topic(DESCRIPTION_TOPIC, "std_msgs/msg/String", qos=[{"durability": "transient_local",
                                                                           "depth": 1}])
    w.write(DESCRIPTION_TOPIC, msgs.json_string(desc), t0_ns)
    w.add_topic(TF_STATIC_TOPIC, tf_static.TF_MESSAGE_TYPE, qos=[tf_static.TF_STATIC_QOS])
    w.write(TF_STATIC_TOPIC, tf_static.encode(tf_static.static_transforms(
        description=desc, **tf_static.frame_messages(L, t0_ns))), t0_ns)
    ch = _add_topics(w, L)
    k = 0
    written = 0
    dt_ns = cfg.dt_ns
    while k < n_total:
        n = min(twin.block, n_total - k)
        anem, _W, outp, _f = twin.advance(n)
        for i in range(n):
            step = k + i
            if step < n_spin or (step - n_spin) % dec:
                continue
            _write_sample(w, ch, L, anem[i], outp, i, t0_ns + (step - n_spin) * dt_ns, rng, nz)
            written += 1
        k += n
        if progress is not None:
            progress(k, n_total)
    w.close()
    params["messages"] = w.message_count
    params["samples"] = written
    (Path(out) / "sample_parameters.json").write_text(json.dumps(params, indent=1))
    return params
