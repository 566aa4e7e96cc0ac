"""Faults with real node processes: bad messages, bad measured samples, a silent sensor, kill -9, bad
parameters. Each node keeps running, names the problem on /diagnostics, never publishes NaN."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from twin_ros_helpers import node_args, ros_node, small_config, spin_until, supervised

from skewwind_ros.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    FORCE_TOPIC,
    MOTION_TOPIC,
    SENSORS_TOPIC,
    WIND_TOPIC,
    sensor_topic,
)

pytestmark = pytest.mark.ros


def _diag_texts(store):
    return [(s.name, s.level[0], s.message) for arr in store for s in arr.status]


def _has(store, name_part, text):
    return any(name_part in n and text in m for n, _lv, m in _diag_texts(store))


@pytest.mark.timeout(120)
def test_structure_rejects_bad_force_messages(ros_env, tmp_path):
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos
    from skewwind_ros.twin import build_layout, load_twin_config

    cfg_path = small_config(tmp_path)
    cfg = load_twin_config(cfg_path)
    E = build_layout(cfg).n_elements
    F_FIELDS = msgs.TABLES[FORCE_TOPIC].fields
    dt = cfg.dt_ns
    # live mode: every accepted block is published at once (lockstep gathers one-row blocks)
    with supervised([{"name": "structure", "node": "structure", "args": node_args(cfg_path, mode="live")}],
                    ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, outs = [], []
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        sub = node.create_subscription(PointCloud2, SENSORS_TOPIC, outs.append, qos.LOCKSTEP)
        pub = node.create_publisher(PointCloud2, FORCE_TOPIC, qos.LOCKSTEP)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1,
                          60.0), log.getvalue()
        good = np.full((1, E, 6), 100.0)
        nan = msgs.table_to_cloud(good, F_FIELDS, dt, "bridge")
        raw = bytearray(bytes(nan.data))
        raw[8 * 6 * 5 + 8:8 * 6 * 5 + 16] = np.array([np.nan]).tobytes()  # element 5, fy
        nan.data = bytes(raw)
        sequence = [
            msgs.table_to_cloud(good, F_FIELDS, 0, "bridge"),                    # ok: step 0
            msgs.table_to_cloud(good[:, :-1], F_FIELDS, dt, "bridge"),           # wrong array size
            msgs.table_to_cloud(good, F_FIELDS, dt, "enu"),                      # wrong frame
            nan,                                                                 # NaN
            msgs.table_to_cloud(good, F_FIELDS, 0, "bridge").__class__(),        # empty cloud (no fields)
            msgs.table_to_cloud(good, F_FIELDS, dt, "bridge"),                   # ok: step 1
            msgs.table_to_cloud(good, F_FIELDS, dt, "bridge"),                   # duplicate stamp
            msgs.table_to_cloud(good, F_FIELDS, 4 * dt, "bridge"),               # ok, but 2 steps missing
            msgs.table_to_cloud(good, F_FIELDS, 3 * dt, "bridge"),               # out of order
        ]
        for m in sequence:
            pub.publish(m)
            ex.spin_once(timeout_sec=0.02)
        expect = [("forces", "wrong array size"), ("forces", "wrong frame"), ("forces", "non-finite"),
                  ("forces", "fields"), ("forces", "duplicate"), ("gap", "2 steps missing"),
                  ("forces", "out-of-order")]
        ok = spin_until(ex, lambda: all(_has(diags, f"structure/{i}", t) for i, t in expect)
                        and len(outs) >= 3, 30.0)
        assert ok, f"{sorted(set(_diag_texts(diags)))}\n{log.getvalue()[-3000:]}"
        assert sup.procs["structure"].popen.poll() is None  # still running
        spin_until(ex, lambda: False, 0.3)
        assert len(outs) == 3
        for m in outs:
            assert np.all(np.isfinite(msgs.cloud_to_table(m)))


@pytest.mark.timeout(120)
def test_measured_anemometer_faults_and_silent_sensor(ros_env, tmp_path):
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, Vector3Stamped, qos

    cfg_path = small_config(tmp_path)
    args = node_args(cfg_path, mode="live", source="measured", silent_timeout_s=0.5, sensor_qos="reliable")
    with supervised([{"name": "anemometer", "node": "anemometer", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, fields = [], []
        # matched before the first sample: a fault is published at once, a later reader misses it
        dsub = node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        node.create_subscription(PointCloud2, WIND_TOPIC, fields.append, qos.RELIABLE)
        pubs = {i: node.create_publisher(Vector3Stamped, sensor_topic("anemometer", i), qos.RELIABLE)
                for i in ("W1", "W2")}
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                          and dsub.get_publisher_count() >= 1, 60.0), log.getvalue()
        rng = np.random.default_rng(0)
        last = {}
        t_end = time.monotonic() + 3.0
        k = 0
        while time.monotonic() < t_end:
            now = node.get_clock().now().nanoseconds
            for i, p in pubs.items():
                v = np.array([30.0, 0.0, 0.0]) + rng.standard_normal(3)
                frame = "enu"
                stamp = now
                if i == "W1" and k == 10:
                    v[1] = np.nan                      # NaN sample
                if i == "W1" and k == 20:
                    frame = "bridge"                   # wrong frame
                if i == "W2" and k == 15:
                    stamp = last[i]                    # duplicate stamp
                if i == "W2" and k == 25:
                    stamp = last[i] - 10_000_000       # out-of-order stamp
                p.publish(msgs.vector3_stamped(v, stamp, frame))
                last[i] = now
            k += 1
            spin_until(ex, lambda: False, 0.05)
        expect = [("anemometer/W1", "non-finite"), ("anemometer/W1", "wrong frame"),
                  ("anemometer/W2", "duplicate"), ("anemometer/W2", "out-of-order"),
                  ("anemometer/W3", "silent")]
        ok = spin_until(ex, lambda: all(_has(diags, i, t) for i, t in expect), 10.0)
        assert ok, f"{sorted(set(_diag_texts(diags)))}\n{log.getvalue()[-3000:]}"
        assert sup.procs["anemometer"].popen.poll() is None
        assert len(fields) > 10
        tables = [msgs.cloud_to_table(m) for m in fields]   # raises on NaN
        assert all(np.all(np.isfinite(t)) for t in tables)
        # degraded to the two healthy sensors (W3 silent), reported on the field item
        assert spin_until(ex, lambda: _has(diags, "anemometer/field", "2/3 anemometers used"), 5.0)


@pytest.mark.timeout(180)
def test_kill_9_restart_resumes_live_outputs_and_parameters_are_validated(ros_env, tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos
    from skewwind_ros.twin import load_twin_config

    cfg_path = small_config(tmp_path)
    dt_ns = load_twin_config(cfg_path).dt_ns
    live = node_args(cfg_path, mode="live")
    nodes = [{"name": n, "node": n, "args": live} for n in ("structure", "aero_forces", "flutter_monitor",
                                                           "anemometer")]
    with supervised(nodes, ros_env, tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        outs, diags, out_steps, force_steps, writers = [], [], [], set(), []

        def steps(m):  # the twin steps a table's rows are (stamps rounded to the nearest step)
            k0 = (msgs.ns_from_stamp(m.header.stamp) + dt_ns // 2) // dt_ns
            return range(k0, k0 + msgs.cloud_to_table(m).shape[0])

        def on_out(m, info):  # with the writer's id: the restarted process is another writer
            outs.append(m)
            out_steps.extend(steps(m))
            writers.append(repr(info["publisher_gid"]))

        node.create_subscription(PointCloud2, SENSORS_TOPIC, on_out, qos.LOCKSTEP)
        node.create_subscription(PointCloud2, FORCE_TOPIC, lambda m: force_steps.update(steps(m)),
                                 qos.LOCKSTEP)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        assert spin_until(ex, lambda: len(outs) >= 20, 90.0), log.getvalue()[-3000:]

        # parameters: validated on set, rejected with a reason naming the rule
        cli = node.create_client(SetParameters, "/flutter_monitor/set_parameters")
        assert cli.wait_for_service(timeout_sec=10.0)

        def set_param(name, value):
            v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            p = Parameter(name=name, value=v)
            fut = cli.call_async(SetParameters.Request(parameters=[p]))
            assert spin_until(ex, fut.done, 10.0)
            return fut.result().results[0]

        r = set_param("error_margin", 2.0)
        assert not r.successful and "warn_margin" in r.reason
        r = set_param("warn_margin", 1000.0)
        assert not r.successful  # outside the declared range (rcl)
        assert set_param("warn_margin", 2.5).successful

        pid = sup.pid("structure")
        os.kill(pid, signal.SIGKILL)
        assert spin_until(ex, lambda: sup.procs["structure"].popen.pid != pid, 10.0)
        # resumed: the restarted structure (another writer) predicts again, and it loses no step of the
        # forces it is given once it runs, nor repeats one
        old = set(writers)
        assert "None" not in old
        assert spin_until(ex, lambda: set(writers) - old, 90.0), log.getvalue()[-3000:]
        first = next(j for j, w in enumerate(writers) if w not in old)
        k_dead, k_back = max(k for m in outs[:first] for k in steps(m)), steps(outs[first])[0]
        want = set(range(k_back, k_back + 40))

        def caught_up():
            return max(force_steps) >= k_back + 40 and (want & force_steps) <= set(out_steps)

        assert spin_until(ex, caught_up, 60.0), (sorted((want & force_steps) - set(out_steps)),
                                                 log.getvalue()[-3000:])
        assert k_back > k_dead and out_steps == sorted(set(out_steps))  # in order, no step twice
        assert spin_until(ex, lambda: any("structure/restart" in n and lv == 1 and "gap" in m
                                          for n, lv, m in _diag_texts(diags)), 10.0)
        for m in outs[-5:]:
            assert np.all(np.isfinite(msgs.cloud_to_table(m)))

        # the source of the chain too: after a kill -9 of the anemometer its restart WARN clears by itself
        # (10 s after its first output), it does not stick
        pid = sup.pid("anemometer")
        os.kill(pid, signal.SIGKILL)
        assert spin_until(ex, lambda: sup.procs["anemometer"].popen.pid != pid, 10.0)
        assert spin_until(ex, lambda: any("anemometer/restart" in n and lv == 0 and "running normally" in m
                                          for n, lv, m in _diag_texts(diags)), 90.0), \
            sorted({(n, lv, m) for n, lv, m in _diag_texts(diags) if "restart" in n})


@pytest.mark.timeout(120)
def test_measured_anemometers_conditional_field(ros_env, tmp_path):
    """reconstruction: conditional -> the element field follows the measurements one segment late, with
    contiguous stamps of the time it describes, finite."""
    from skewwind_ros import msgs
    from skewwind_ros.msgs import PointCloud2, Vector3Stamped, qos

    cfg_path = small_config(tmp_path)
    args = node_args(cfg_path, mode="live", source="measured", sensor_qos="reliable",
                     reconstruction="conditional", conditional_hop_s=0.5, conditional_long_hop_s=5.0)
    with supervised([{"name": "anemometer", "node": "anemometer", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        fields = []
        node.create_subscription(PointCloud2, WIND_TOPIC, fields.append, qos.RELIABLE)
        pubs = {i: node.create_publisher(Vector3Stamped, sensor_topic("anemometer", i), qos.RELIABLE)
                for i in ("W1", "W2", "W3")}
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 60.0), \
            log.getvalue()
        rng = np.random.default_rng(1)
        t_start = node.get_clock().now().nanoseconds
        t_end = time.monotonic() + 5.0
        while time.monotonic() < t_end:
            now = node.get_clock().now().nanoseconds
            for p in pubs.values():
                v = np.array([30.0, 0.0, 0.0]) + rng.standard_normal(3)
                p.publish(msgs.vector3_stamped(v, now, "enu"))
            spin_until(ex, lambda: False, 0.05)
        assert len(fields) >= 2, log.getvalue()[-3000:]
        stamps = [msgs.ns_from_stamp(m.header.stamp) for m in fields]
        assert stamps == sorted(stamps) and stamps[0] >= t_start - 10**9
        for m in fields:
            tab = msgs.cloud_to_table(m)
            assert np.all(np.isfinite(tab)) and 25.0 < tab[..., 3].mean() < 35.0
        assert sup.procs["anemometer"].popen.poll() is None


@pytest.mark.timeout(150)
def test_composed_mode_serves_observers_and_names_outside_publishers(ros_env, tmp_path):
    """Composed mode hands wind/forces/motion over in-process; an observer outside still receives them, and a
    second producer outside the process (not received in this mode) is named on /diagnostics."""
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos

    cfg_path = small_config(tmp_path, duration_s=600.0)  # live: outlasts the latency warm-up
    nodes = [{"name": "twin", "cmd": ["python", "-m", "skewwind_ros.nodes.composed", "--ros-args",
                                      *node_args(cfg_path, mode="live")]}]
    with supervised(nodes, ros_env, tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, winds, preds = [], [], []
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        node.create_subscription(PointCloud2, WIND_TOPIC, winds.append, qos.RELIABLE)
        node.create_subscription(PointCloud2, SENSORS_TOPIC, preds.append, qos.RELIABLE)
        assert spin_until(ex, lambda: len(winds) >= 5 and len(preds) >= 5, 90.0), log.getvalue()[-3000:]
        intruder = node.create_publisher(PointCloud2, FORCE_TOPIC, qos.RELIABLE)
        assert spin_until(ex, lambda: _has(diags, "structure", "outside this process"), 20.0), \
            [t for t in _diag_texts(diags) if "structure" in t[0]][-5:]
        node.destroy_publisher(intruder)
        assert spin_until(ex, lambda: _has(diags, "structure", "in-process streams only"), 20.0)
        n = len(preds)
        assert spin_until(ex, lambda: len(preds) >= n + 5, 10.0)  # predictions went on throughout
        # live mode: the structure reports the sample -> prediction age (p50/p99/max over the last 60 s, the
        # first 10 s of output left out) against the machine floor it measures
        def lat():  # statuses over at least 5 samples (a loaded machine may deliver the first ones slowly)
            return [s for arr in diags for s in arr.status
                    if s.name.endswith("latency") and "p99" in s.message
                    and float({kv.key: kv.value for kv in s.values}.get("samples", 0)) >= 5]

        assert spin_until(ex, lambda: lat(), 90.0), [t for t in _diag_texts(diags) if "latency" in t[0]][-3:]
        lat = lat()
        vals = {kv.key: float(kv.value) for kv in lat[-1].values}
        assert 0.0 < vals["p50_ms"] <= vals["p99_ms"] <= vals["max_ms"] < 5000.0 and vals["samples"] >= 5
        assert 0.0 < vals["floor_ms"] < vals["threshold_ms"]
        assert lat[-1].level == b"\x00", (lat[-1].message, vals)  # a healthy pipeline: no latency WARN
        assert not _has(diags, "structure/gap", "steps missing")  # live stamps on a step grid: no false gap


@pytest.mark.timeout(180)
def test_lockstep_measured_source_waits_for_late_sensors(ros_env, tmp_path):
    """Lockstep on measured (replayed) anemometers: a block is released only once every sensor has reached
    it, however slowly the samples come; a sensor that stops is waited for measured_wait_s, then the block
    goes without it (named on /diagnostics) and it is degraded as silent."""
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, Vector3Stamped, qos
    from skewwind_ros.twin import load_twin_config

    cfg_path = small_config(tmp_path, duration_s=4.0, block_size=20)
    dt = load_twin_config(cfg_path).dt_ns
    common = node_args(cfg_path)
    anem = common + ["-p", "source:=measured", "-p", "expected_nodes:=[aero_forces,structure]",
                     "-p", "measured_wait_s:=1.0", "-p", "silent_timeout_s:=0.5", "-p", "window:=4",
                     "-p", "gap_timeout_s:=60.0"]
    nodes = [{"name": "structure", "node": "structure", "args": common},
             {"name": "aero_forces", "node": "aero_forces", "args": common},
             {"name": "anemometer", "node": "anemometer", "args": anem}]
    with supervised(nodes, ros_env, tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, fields = [], []
        # matched before the first sample: a fault is published at once, a later reader misses it
        dsub = node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        node.create_subscription(PointCloud2, WIND_TOPIC, fields.append, qos.LOCKSTEP)
        pubs = {i: node.create_publisher(Vector3Stamped, sensor_topic("anemometer", i), qos.LOCKSTEP)
                for i in ("W1", "W2", "W3")}
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                          and dsub.get_publisher_count() >= 3, 60.0), log.getvalue()[-3000:]
        spin_until(ex, lambda: False, 2.0)   # the pipeline is ready and waits: no sample yet, no block
        assert not fields
        rng = np.random.default_rng(1)

        def send(k0, k1, ids):
            for k in range(k0, k1):
                for i in ids:
                    pubs[i].publish(msgs.vector3_stamped(np.array([30.0, 0.0, 0.0]) + rng.standard_normal(3),
                                                         k * dt, "enu"))

        send(0, 20, ("W1",))                 # one sensor first, after a long idle: wait for the others
        spin_until(ex, lambda: False, 0.3)
        assert not fields
        for b in range(2):                   # 2 blocks of samples, slower than the pipeline could go
            send(20 * b, 20 * b + 20, ("W2", "W3") if b == 0 else ("W1", "W2", "W3"))
            assert spin_until(ex, lambda b=b: len(fields) >= b + 1, 20.0), log.getvalue()[-3000:]
            spin_until(ex, lambda: False, 0.4)
            assert len(fields) == b + 1      # not one block ahead of the data
        assert _has(diags, "anemometer/measured", "waiting for the first measured sample")
        assert not _has(diags, "anemometer/W", "silent")
        assert not _has(diags, "anemometer/measured", "had not reached")
        send(40, 80, ("W1", "W2"))           # W3 stops: waited for, then released without it
        assert spin_until(ex, lambda: len(fields) >= 4, 30.0), log.getvalue()[-3000:]
        named = "['W3'] had not reached it"
        assert spin_until(ex, lambda: _has(diags, "anemometer/measured", named), 10.0), \
            sorted(set(_diag_texts(diags)))
        assert spin_until(ex, lambda: _has(diags, "anemometer/W3", "silent"), 10.0)
        assert all(np.all(np.isfinite(msgs.cloud_to_table(m))) for m in fields)


@pytest.mark.timeout(150)
def test_structure_on_sim_time_gaps_future_stamps_and_absurd_forces(ros_env, tmp_path):
    """Lockstep structure on sim time (/clock from the test): stamps that straddle step boundaries raise no
    gap while a real one is counted; a table stamped an hour ahead is dropped and does not lock the stream
    out; absurd finite forces (1e190 N/m) are never integrated: every prediction stays finite and
    plausible."""
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos
    from skewwind_ros.twin import build_layout, load_twin_config

    cfg_path = small_config(tmp_path, block_size=5)
    cfg = load_twin_config(cfg_path)
    E = build_layout(cfg).n_elements
    F_FIELDS = msgs.TABLES[FORCE_TOPIC].fields
    dt = cfg.dt_ns
    with supervised([{"name": "structure", "node": "structure", "args": node_args(cfg_path)}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, outs = [], []
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        sub = node.create_subscription(PointCloud2, MOTION_TOPIC, outs.append, qos.LOCKSTEP)
        pub = node.create_publisher(PointCloud2, FORCE_TOPIC, qos.LOCKSTEP)
        clock = node.create_publisher(msgs.Clock, CLOCK_TOPIC, qos.LOCKSTEP)
        sens = []
        node.create_subscription(PointCloud2, SENSORS_TOPIC, sens.append, qos.LOCKSTEP)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1,
                          60.0), log.getvalue()
        rng = np.random.default_rng(3)
        blk = np.full((5, E, 6), 50.0)
        sent = 0

        def send(k, jitter=0.0, F=blk, ahead_s=0.0):
            nonlocal sent
            t = int(k * dt + jitter * dt)
            clock.publish(msgs.clock_msg(k * dt))
            pub.publish(msgs.table_to_cloud(F, F_FIELDS, t + int(ahead_s * 1e9), "bridge"))
            sent += 1
            ex.spin_once(timeout_sec=0.01)

        for b in range(12):                  # stamps up to 0.45 dt off the step grid, either side
            send(5 * b, rng.uniform(-0.45, 0.45) if b else 0.0)
        send(60, ahead_s=3600.0)             # stamped an hour ahead of /clock
        send(60)                             # the sane table right after it is accepted
        bad = blk.copy()
        bad[2, 10, 1] = 1e190
        send(65, F=bad)                      # absurd finite force
        send(85)                             # 15 steps missing (3 blocks)
        expect = [("structure/forces", "ahead of the node clock"), ("structure/forces", "1e+190 N/m"),
                  ("structure/gap", "15 steps missing")]
        ok = spin_until(ex, lambda: all(_has(diags, i, t) for i, t in expect) and len(outs) >= 15, 30.0)
        assert ok, f"{sorted(set(_diag_texts(diags)))}\n{log.getvalue()[-3000:]}"
        gaps = [m for n, _lv, m in _diag_texts(diags) if "structure/gap" in n]
        assert all("15 steps missing" in m for m in gaps), gaps   # no false gap from the straddling stamps
        assert sup.procs["structure"].popen.poll() is None
        spin_until(ex, lambda: len(sens) >= 15, 10.0)
        tabs = [msgs.cloud_to_table(m) for m in sens]
        assert len(tabs) == 15                                      # 12 + the sane one + the gated + 1
        assert all(np.all(np.isfinite(t)) and np.abs(t).max() < 100.0 for t in tabs)
        # a past gap is forgotten: contiguous tables for more than GAP_CLEAR_S of stream time clear it
        from skewwind_ros.nodes.structure import GAP_CLEAR_S

        n_clear = int(np.ceil(GAP_CLEAR_S * 1e9 / (5 * dt))) + 2
        for k in range(90, 90 + 5 * n_clear, 5):
            send(k)
        cleared = spin_until(ex, lambda: any("structure/gap" in n and lv == 0 and "no gap for" in m
                                             for n, lv, m in _diag_texts(diags)), 30.0)
        assert cleared, sorted({(n, lv, m) for n, lv, m in _diag_texts(diags) if "gap" in n})


@pytest.mark.timeout(150)
def test_error_from_the_physics_in_a_callback_drops_the_input_and_the_node_goes_on(ros_env, tmp_path):
    """A wind table whose mean inclination is outside the coefficient table (gate opened wide so the physics
    sees it) raises a ValueError deep in the theory: the table is dropped and named, the node stays up (on
    the old code it exited 2 and the supervisor stopped everything) and the next table is served."""
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos
    from skewwind_ros.twin import build_layout, load_twin_config
    from skewwind_ros.twin.load_stage import element_mean_wind

    cfg_path = small_config(tmp_path)
    cfg = load_twin_config(cfg_path)
    layout = build_layout(cfg)
    W_FIELDS = msgs.TABLES[WIND_TOPIC].fields
    args = node_args(cfg_path, mode="live", gate_wind_inclination_deg=89.0)
    with supervised([{"name": "aero_forces", "node": "aero_forces", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, outs = [], []
        dsub = node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        sub = node.create_subscription(PointCloud2, FORCE_TOPIC, outs.append, qos.RELIABLE)
        pub = node.create_publisher(PointCloud2, WIND_TOPIC, qos.RELIABLE)
        # /diagnostics matched too: the drop is published at once and not again (the next table clears it)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1
                          and dsub.get_publisher_count() >= 1, 60.0), log.getvalue()
        U, b, th = element_mean_wind(cfg, layout)
        W = np.zeros((1, layout.n_elements, 6))
        W[0, :, 3], W[0, :, 4], W[0, :, 5] = U, b, th
        steep = W.copy()
        steep[0, :, 5] = np.radians(80.0)
        t = node.get_clock().now().nanoseconds
        pub.publish(msgs.table_to_cloud(steep, W_FIELDS, t, "bridge"))
        pub.publish(msgs.table_to_cloud(W, W_FIELDS, t + cfg.dt_ns, "bridge"))
        ok = spin_until(ex, lambda: _has(diags, "aero_forces/wind", "ValueError: theta") and len(outs) >= 1,
                        30.0)
        assert ok, f"{sorted(set(_diag_texts(diags)))}\n{log.getvalue()[-3000:]}"
        spin_until(ex, lambda: False, 0.5)
        assert sup.procs["aero_forces"].popen.poll() is None and sup.procs["aero_forces"].restarts == 0
        assert not sup.config_errors


@pytest.mark.timeout(150)
def test_measured_future_stamps_and_impossible_samples(ros_env, tmp_path):
    """Measured anemometers stamped a day ahead are dropped and named; their sensors go silent and, all of
    them silent, the field ERROR fires; sane stamps bring them straight back. A physically impossible sample
    (huge vertical component) is dropped at the gate and named."""
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, Vector3Stamped, qos

    cfg_path = small_config(tmp_path)
    args = node_args(cfg_path, mode="live", source="measured", silent_timeout_s=0.3, sensor_qos="reliable")
    with supervised([{"name": "anemometer", "node": "anemometer", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        diags, fields = [], []
        # the diagnostics reader must be matched before the first sample: the node publishes a new fault at
        # once, and a reliable volatile reader matched later never gets it (CI: the 'ahead' status went out
        # before this reader matched, and only 'silent' followed)
        dsub = node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        node.create_subscription(PointCloud2, WIND_TOPIC, fields.append, qos.RELIABLE)
        pubs = {i: node.create_publisher(Vector3Stamped, sensor_topic("anemometer", i), qos.RELIABLE)
                for i in ("W1", "W2", "W3")}
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                          and dsub.get_publisher_count() >= 1, 60.0), log.getvalue()
        rng = np.random.default_rng(2)

        def send(ahead_ns=0, vertical=None):
            now = node.get_clock().now().nanoseconds
            for i, p in pubs.items():
                v = np.array([30.0, 0.0, 0.0]) + rng.standard_normal(3)
                if vertical is not None and i == "W2":
                    v[2] = vertical
                p.publish(msgs.vector3_stamped(v, now + ahead_ns, "enu"))
            spin_until(ex, lambda: False, 0.05)

        day = 86400 * 10**9
        send(day)  # the very first samples a day ahead: they must not become the high-water mark
        ok = False
        for _ in range(200):
            send(day)
            if _has(diags, "anemometer/field", "no healthy anemometer") and \
                    _has(diags, "anemometer/W1", "ahead of the node clock"):
                ok = True
                break
        assert ok, f"{sorted(set(_diag_texts(diags)))}\n{log.getvalue()[-3000:]}"
        for _ in range(200):
            send()
            if _has(diags, "anemometer/field", "3/3 anemometers used"):
                break
        assert _has(diags, "anemometer/field", "3/3 anemometers used"), sorted(set(_diag_texts(diags)))
        assert not _has(diags, "anemometer/W", "out-of-order")
        send(vertical=1e4)
        assert spin_until(ex, lambda: _has(diags, "anemometer/W2", "above the limit"), 10.0)
        assert sup.procs["anemometer"].popen.poll() is None
        assert all(np.all(np.isfinite(msgs.cloud_to_table(m))) for m in fields)
