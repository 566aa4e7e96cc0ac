"""Run the whole twin on the default bridge for a design storm, then print a summary and write plots."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: small products, shared cores
os.environ.setdefault("OMP_NUM_THREADS", "1")

from argparse import SUPPRESS, ArgumentTypeError  # noqa: E402
import json
from pathlib import Path
import re
import signal
import sys
import threading
import time

import numpy as np
import yaml

from skewwind_ros.cli._args import (
    Parser,
    finite_float,
    nonneg_int,
    one_line,
    positive_float,
    positive_int,
    report,
)
from skewwind_ros.cli._run_plots import plots
from skewwind_ros.configkit import ConfigError
from skewwind_ros.contract import BATCH_TOPIC, FLUTTER_STATUS_TOPIC, SENSORS_TOPIC
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.rosenv import process_domain_lease
from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict, feedback_pair_cpus
from skewwind_ros.structure import load_bridge
from skewwind_ros.structure.uncertainty import TARGET_REL_ERR, duration_for, std_uncertainty
from skewwind_ros.twin import RunRecord, Twin, build_layout, load_twin_config
from skewwind_ros.twin.config import TwinConfig

NODES = ("anemometer", "aero_forces", "structure", "flutter_monitor")
FLUTTER_TAIL_WAIT_S = 60.0  # at most this long after the last step for the flutter monitor's last status [s]


# ----------------------------------------------------------------------------------------------- progress
class Progress:
    """One-line progress display: simulated time, real-time factor, ETA."""

    def __init__(self, cfg: TwinConfig, n_total: int, stream=None):
        # sys.stderr when drawn, not when this module was imported (a caller that replaced it, e.g. a
        # test capturing main()'s output, gets the display)
        stream = sys.stderr if stream is None else stream
        self.cfg, self.n_total, self.stream = cfg, n_total, stream
        self.t0 = time.monotonic()
        self.last = 0.0
        self.shown = -1  # last step count drawn
        self.tty = stream.isatty()

    def __call__(self, k: int, n: int | None = None, force: bool = False) -> None:
        now = time.monotonic()
        if k == self.shown and (force or k >= self.n_total):
            return  # already drawn (the final line stays as it was when the last step came in)
        if not force and now - self.last < (0.25 if self.tty else 5.0) and k < self.n_total:
            return
        self.last, self.shown = now, k
        el = max(now - self.t0, 1e-9)
        sim = k * self.cfg.dt
        rtf = sim / el
        eta = (self.n_total - k) * self.cfg.dt / rtf if rtf > 0 else float("inf")
        phase = "spin-up" if k < self.cfg.n_spinup else "storm"
        frac = k / max(self.n_total, 1)
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        line = (f"[{bar}] {sim:7.1f}/{self.n_total * self.cfg.dt:.0f} s simulated ({phase}), "
                f"{rtf:6.1f}x real time, ETA {eta:5.1f} s")
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and k >= self.n_total:
            self.stream.write("\n")
        self.stream.flush()


# ----------------------------------------------------------------------------------------------- lockstep
def _private_ros_domain() -> None:
    """Keep this run's nodes private unless the user chose a domain: loopback discovery, a domain id leased
    for this process (no other run, test or benchmark on the machine holds it)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(process_domain_lease().id)


def _lockstep_spec(cfg: TwinConfig, cfg_path: str, args, out: Path) -> dict:
    """The supervisor's spec of the four node processes in lockstep (logs in ``out/logs``)."""
    from skewwind_ros.nodes.runtime import ACK_WAIT_S  # lazy: loads rclpy (the in-process run needs no ROS)

    common = ["-p", "mode:=lockstep", "-p", f"config:={cfg_path}", "-p", f"seed:={cfg.seed}",
              "-p", f"aero_mode:={cfg.aero.mode}"]
    # per-sensor topics on, at the node files' plotting rate (every 5th sample), or every sample
    per_sample = ["-p", "per_sample_topics:=true"] + (["-p", "per_sample_decimation:=1"]
                                                      if args.per_sample_topics else [])
    # non-linear: aero_forces and structure pass every step back and forth, one at a time; on one CPU their
    # wake-ups stay local (nodes/supervisor.py, cpus): ~10 % faster. Linear: they overlap, leave them free.
    chain = feedback_pair_cpus() if cfg.aero.mode == "nonlinear" else {}
    return {
        "name": "skewwind_run",
        "log_dir": str(out / "logs"),
        "restart": {"max_restarts": 3, "backoff_s": 0.5},
        # a stopped node first waits for its readers' acknowledgements (runtime.await_acks): no SIGKILL before
        "stop_timeout_s": ACK_WAIT_S + 5.0,
        "nodes": [
            {"name": "anemometer", "node": "anemometer", "required": True,
             "args": common + ["-p", "exit_when_done:=true", *per_sample,
                               "-p", f"duration_s:={cfg.n_steps * cfg.dt}", "-p", "gap_timeout_s:=30.0",
                               "-p", f"window:={args.window}",
                               "-p", "expected_nodes:=[" + ",".join(
                                   ["aero_forces", "structure", "flutter_monitor", "skewwind_run",
                                    *args.wait_for_node]) + "]"]},
            {"name": "aero_forces", "node": "aero_forces", "args": common, **chain},
            {"name": "structure", "node": "structure", **chain,
             "args": common + [*per_sample, "-p", "nodes_decimation:=0"]},
            {"name": "flutter_monitor", "node": "flutter_monitor", "args": common},
        ],
    }


def _subscribe_outputs(node, cfg: TwinConfig, S: int, A: int):
    """Subscribe ``node`` to the twin's outputs; returns the arrays they fill: sensor rows (n_steps, S, 6),
    anemometer rows (n_steps, A, 3) (NaN until received), the two received-step masks and the flutter
    statuses as (stamp ns, values)."""
    # lazy: ROS message packages only on the lockstep node path (the in-process run needs no ROS)
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos

    n_total = cfg.n_steps
    sens = np.full((n_total, S, 6), np.nan)
    anem = np.full((n_total, A, 3), np.nan)
    got = np.zeros(n_total, bool)
    got_anem = np.zeros(n_total, bool)
    flutter: list = []
    st = qos.LOCKSTEP

    def on_sensors(m: PointCloud2) -> None:
        k0 = msgs.ns_from_stamp(m.header.stamp) // cfg.dt_ns
        X = msgs.cloud_to_table(m, msgs.TABLES[SENSORS_TOPIC].fields, S)
        sens[k0:k0 + X.shape[0]] = X
        got[k0:k0 + X.shape[0]] = True

    def on_anem(m: PointCloud2) -> None:
        k0 = msgs.ns_from_stamp(m.header.stamp) // cfg.dt_ns
        X = msgs.cloud_to_table(m, msgs.TABLES[BATCH_TOPIC].fields, A)
        anem[k0:k0 + X.shape[0]] = X
        got_anem[k0:k0 + X.shape[0]] = True

    def on_flutter(m: DiagnosticArray) -> None:
        for s in m.status:
            vals = msgs.diagnostic_values(s)
            flutter.append((msgs.ns_from_stamp(m.header.stamp), {"level": s.level[0], "message": s.message,
                                                                   **{k: _num(v) for k, v in vals.items()}}))

    node.create_subscription(PointCloud2, SENSORS_TOPIC, on_sensors, st)
    node.create_subscription(PointCloud2, BATCH_TOPIC, on_anem, st)
    node.create_subscription(DiagnosticArray, FLUTTER_STATUS_TOPIC, on_flutter, st)
    return sens, anem, got, got_anem, flutter


def _run_lockstep(cfg: TwinConfig, cfg_path: str, args, out: Path) -> RunRecord:  # long: run loop, tail
    """The nodes as separate processes under the supervisor, driven in lockstep; outputs collected here."""
    # lazy: rclpy only on the lockstep node path (the in-process run needs no ROS)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from skewwind_ros.nodes.lockstep import Readiness  # lazy: loads rclpy, as above
    from skewwind_ros.nodes.runtime import ACK_WAIT_S  # lazy: loads rclpy, as above

    _private_ros_domain()
    layout = build_layout(cfg)
    n_total = cfg.n_steps
    spec = _lockstep_spec(cfg, cfg_path, args, out)
    sup = Supervisor(config_from_dict(spec, Path.cwd()), echo=sys.stdout if args.verbose else None)
    apply_loopback_profile()  # this process too (after the supervisor copied the environment)
    rclpy.init(args=["skewwind_run"])
    node = Node("skewwind_run", parameter_overrides=[])
    sens, anem, got, got_anem, flutter = _subscribe_outputs(node, cfg, len(layout.sensors),
                                                            len(layout.anemometers))
    Readiness(node, lambda: all(node.count_publishers(t) >= 1 for t in (
        SENSORS_TOPIC, BATCH_TOPIC, FLUTTER_STATUS_TOPIC)))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    prog = Progress(cfg, n_total)
    stop = threading.Event()

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, lambda *_: stop.set())
    print(f"skewwind run: starting {len(NODES)} node processes in lockstep (logs: {out / 'logs'})",
          file=sys.stderr)
    sup.start()
    started = time.monotonic()
    # the flutter stage reports at the end of every simulated second (FlutterStage.update): the last one due
    per_s = max(1, int(round(1.0 / cfg.dt)))
    last_status_ns = ((n_total // per_s) * per_s - 1) * cfg.dt_ns
    first_output: list[float] = []
    done_at = 0.0
    waiting_said = False
    try:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)
            if not sup.poll():
                print("\nskewwind run: the anemometer node ended: " + "; ".join(sup.events[-3:]),
                      file=sys.stderr)
                break
            k = int(got.sum())
            if args.wait_for_node and not k and not waiting_said and time.monotonic() - started > 30.0:
                waiting_said = True
                print(f"skewwind run: no step yet after 30 s; the clock master also waits for "
                      f"{', '.join(args.wait_for_node)} (--wait-for-node) to announce itself ready",
                      file=sys.stderr)
            if k and not done_at:  # once every step is in, only the anemometer rows are awaited
                if not first_output:  # the real-time factor counts from the first output, not start-up
                    first_output.append(time.monotonic())
                    prog.t0 = first_output[0] - k * cfg.dt / 50.0
                prog(k)
            if got.all():
                # the anemometer rows and the flutter statuses of the last blocks may still be in flight (the
                # flutter monitor runs niced, off the lockstep's critical path): wait for them (bounded)
                done_at = done_at or time.monotonic()
                waited = time.monotonic() - done_at
                flutter_in = bool(flutter) and max(t for t, _ in flutter) >= last_status_ns
                if (got_anem.all() or waited > 10.0) and (flutter_in or waited > FLUTTER_TAIL_WAIT_S):
                    if not flutter_in:
                        print(f"\nskewwind run: the flutter monitor's last status (t = "
                              f"{last_status_ns / 1e9:g} s) did not arrive within {FLUTTER_TAIL_WAIT_S:g} s; "
                              f"{len(flutter)} statuses in",
                              file=sys.stderr)
                    break
            if time.monotonic() - started > args.timeout_s:
                print(f"\nskewwind run: timeout after {args.timeout_s} s", file=sys.stderr)
                break
    finally:
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        # the nodes' writers wait (at most ACK_WAIT_S) until every reader, e.g. a recorder beside the run, has
        # acknowledged their last samples (runtime.await_acks): stopped before, its tail would be lost
        print(f"\nskewwind run: stopping the nodes (each first waits up to {ACK_WAIT_S:g} s until every "
              "reader has their last samples)", file=sys.stderr, flush=True)
        sup.stop()
        ex.remove_node(node)
        node.destroy_node()
        rclpy.shutdown()
    prog(int(got.sum()), force=True)
    if not got.all():
        missing = np.flatnonzero(~got)
        raise RuntimeError(f"the node pipeline delivered {got.sum()} of {n_total} steps (first missing step "
                           f"{missing[0]}); see the logs in {out / 'logs'}")
    return RunRecord(np.arange(n_total) * cfg.dt, sens, anem, flutter, [s.id for s in layout.sensors],
                     [s.kind for s in layout.sensors], [s.id for s in layout.anemometers], cfg.n_spinup)


def _num(v: str):
    if v in ("true", "false"):
        return v == "true"
    try:
        return float(v)
    except ValueError:
        return v


# ----------------------------------------------------------------------------------------------- summary
def summary(rec: RunRecord, cfg: TwinConfig, std_accuracy: float = TARGET_REL_ERR) -> dict:
    """Std (with its statistical uncertainty) and max response per sensor after spin-up, and the minimum
    flutter margin.

    Each std comes with ``std_rel_err``, its relative 1-sigma statistical error from the record's own
    periodogram (structure/uncertainty.py); ``std_accuracy`` is the accuracy asked for: ``record`` says how
    many stds miss it and the duration the record would need.
    """
    k0 = rec.n_spinup
    s = rec.sensors[k0:]
    T = float(s.shape[0] * cfg.dt)
    out = {"duration_s": T, "spinup_s": cfg.spinup, "sensors": {}}
    worst, n_over, n_std, n_lower = 0.0, 0, 0, 0
    for j, (sid, kind) in enumerate(zip(rec.sensor_ids, rec.sensor_kinds)):
        x = s[:, j, :3] if kind == "accelerometer" else s[:, j, 3:6]
        unit = "m/s^2" if kind == "accelerometer" else "m"
        sd = x.std(0)
        e, lower = std_uncertainty(x)
        out["sensors"][sid] = {"kind": kind, "unit": unit, "frame": "bridge (Gs) x, y, z",
                               "mean": x.mean(0).tolist(), "std": sd.tolist(),
                               "std_rel_err": [None if not np.isfinite(v) else float(v) for v in e],
                               "std_rel_err_is_lower_bound": lower.tolist(),
                               "max_abs": np.abs(x).max(0).tolist()}
        live = np.isfinite(e) & (sd > 1e-9 * max(float(np.abs(sd).max()), 1e-300))
        n_std += int(live.sum())
        n_over += int((e[live] > std_accuracy).sum())
        n_lower += int(lower[live].sum())
        worst = max(worst, float(e[live].max()) if live.any() else 0.0)
    out["record"] = {"std_accuracy": float(std_accuracy), "worst_std_rel_err": worst, "stds": n_std,
                     "stds_over_accuracy": n_over, "too_short": n_over > 0, "lower_bounds": n_lower,
                     "needed_duration_s": float(duration_for(worst, T, std_accuracy)) if worst > 0 else T}
    t_spin = k0 * cfg.dt_ns
    m = [st for t, st in rec.flutter if t >= t_spin and isinstance(st.get("margin"), float)]
    if m:
        i = int(np.argmin([x["margin"] for x in m]))
        out["flutter"] = {"min_margin": m[i]["margin"], "U_cr_mps": m[i].get("U_cr_mps"),
                          "U_mean_mps": m[i].get("U_mean_mps"),
                          "direction_from_deg": m[i].get("direction_from_deg"),
                          "critical_damping_ratio": m[i].get("critical_damping_ratio"), "reports": len(m)}
    a = rec.anemometers[k0:]
    out["anemometers"] = {}
    for j, aid in enumerate(rec.anemometer_ids):
        sp = np.linalg.norm(a[:, j, :2], axis=1)
        ok = np.isfinite(sp)  # rows never received stay NaN in the record: counted, never averaged in
        out["anemometers"][aid] = {"mean_speed_mps": float(sp[ok].mean()) if ok.any() else None,
                                   "std_speed_mps": float(sp[ok].std()) if ok.any() else None,
                                   "samples": int(ok.sum()), "missing_samples": int((~ok).sum())}
    return out


def print_summary(sm: dict, cfg: TwinConfig, file=None) -> None:
    file = sys.stdout if file is None else file  # the stdout of the call, not of the import (as Progress)
    p = lambda *a: print(*a, file=file)  # noqa: E731
    p("")
    p(f"== skewwind twin: {cfg.bridge}, {cfg.aero.mode} {cfg.aero.model} aero, "
      f"U = {cfg.wind.get('U')} m/s from {cfg.wind.get('direction_from_deg', 0.0)} deg, seed {cfg.seed}")
    p(f"   {sm['duration_s']:.0f} s analysed after a discarded {sm['spinup_s']:.0f} s spin-up")
    p("   NOTE: floating bridge - wave loads are NOT modelled (wind only).")
    p("")
    p(f"   {'sensor':<6} {'kind':<14} {'std x':>14} {'std y':>14} {'std z':>14}   {'max|x|':>9} "
      f"{'max|y|':>9} {'max|z|':>9}  unit (Gs axes)")

    def pm(v, e, lo):
        return f"{v:8.4f}" + (f" {'≥' if lo else '±'}{100 * e:3.0f}%" if e is not None else "      ")

    for sid, d in sm["sensors"].items():
        sd, mx, er = d["std"], d["max_abs"], d.get("std_rel_err", [None] * 3)
        lo = d.get("std_rel_err_is_lower_bound", [False] * 3)
        cols = " ".join(f"{pm(sd[i], er[i], lo[i]):>14}" for i in range(3))
        p(f"   {sid:<6} {d['kind']:<14} {cols}   {mx[0]:9.4f} {mx[1]:9.4f} {mx[2]:9.4f}  {d['unit']}")
    r = sm.get("record")
    if r:
        p(f"   ± = 1-sigma statistical error of each std from the record's own spectrum (the std of a "
          f"{sm['duration_s']:.0f} s record of a lightly damped bridge scatters from record to record)")
        if r.get("lower_bounds"):
            p(f"   ≥ = lower bound: {r['lower_bounds']} stds are dominated by a peak narrower than the "
              "record resolves (record shorter than the mode's correlation time); their true error is larger")
        if r["too_short"]:
            at_least = "at least " if r.get("lower_bounds") else "about "
            p(f"   RECORD TOO SHORT for the accuracy asked ({100 * r['std_accuracy']:.0f} %): "
              f"{r['stds_over_accuracy']} of {r['stds']} stds miss it (worst "
              f"±{100 * r['worst_std_rel_err']:.0f} %); {at_least}{r['needed_duration_s']:.0f} s of record "
              "would meet it (--duration, --std-accuracy)")
        else:
            p(f"   every std within the accuracy asked ({100 * r['std_accuracy']:.0f} %; worst "
              f"±{100 * r['worst_std_rel_err']:.1f} %)")
    for aid, d in sm["anemometers"].items():
        if d["mean_speed_mps"] is None:
            p(f"   {aid:<6} {'anemometer':<14} no samples received")
            continue
        miss = f" ({d['missing_samples']} samples not received)" if d["missing_samples"] else ""
        p(f"   {aid:<6} {'anemometer':<14} mean horizontal speed {d['mean_speed_mps']:.2f} m/s, std "
          f"{d['std_speed_mps']:.2f} m/s{miss}")
    f = sm.get("flutter")
    if f:
        p("")
        if np.isfinite(f["min_margin"]):
            p(f"   minimum flutter margin {f['min_margin']:.2f} (U_cr {f['U_cr_mps']:.1f} m/s vs U_mean "
              f"{f['U_mean_mps']:.1f} m/s from {f['direction_from_deg']:.0f} deg; critical-mode damping "
              f"ratio {f['critical_damping_ratio']:.4f})")
        else:
            p(f"   minimum flutter margin: no flutter found below the solver's search limit (U_mean "
              f"{f['U_mean_mps']:.1f} m/s from {f['direction_from_deg']:.0f} deg; least-damped mode "
              f"damping ratio {f['critical_damping_ratio']:.4f}; {f['reports']} reports)")


def _node_name(v: str) -> str:
    """A ROS node name (letters, digits, underscores; not starting with a digit) for ``--wait-for-node``."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", v):
        raise ArgumentTypeError(f"not a ROS node name: {v!r} (letters, digits and '_', not starting with a "
                                "digit)")
    return v


def _parser() -> Parser:
    """The command line of ``skewwind run``."""
    ap = Parser(prog="skewwind run", description=__doc__)
    ap.add_argument("--config", default="", help="twin YAML (default: the package's config/twin.yaml)")
    ap.add_argument("--in-process", action="store_true",
                    help="all stages in this process (skewwind_ros.twin.Twin, no ROS); default: the nodes as "
                    "separate processes, lockstep")
    # before the rename, "composed" meant this ROS-free run; it now means only the ROS nodes in one process
    # (skewwind_ros.nodes.composed)
    ap.add_argument("--composed", action="store_true", dest="composed_alias", help=SUPPRESS)
    ap.add_argument("--duration", type=finite_float, help="analysed storm duration after spin-up [s]")
    ap.add_argument("--spinup", type=finite_float, help="discarded spin-up [s]")
    ap.add_argument("--seed", type=nonneg_int, help="turbulence seed")
    ap.add_argument("--aero-mode", choices=("linear", "nonlinear"), help="aerodynamic coupling")
    ap.add_argument("--out", default="skewwind_out", help="output folder (default ./skewwind_out)")
    ap.add_argument("--per-sample-topics", action="store_true",
                    help="per-sensor topics at every sample (default every 5th: plotting; slower)")
    ap.add_argument("--window", type=positive_int, default=8, help="lockstep blocks in flight (default 8)")
    ap.add_argument("--timeout-s", type=positive_float, default=1800.0,
                    help="give up after this wall time [s]")
    ap.add_argument("--verbose", action="store_true", help="echo the node logs")
    ap.add_argument("--wait-for-node", action="append", default=[], metavar="NAME", type=_node_name,
                    help="step only once node NAME announced itself ready (repeatable), e.g. 'recorder': a "
                    "recorder started with explicit topics, so that its bag holds the run from the start "
                    "(docs/bag.md); the run waits for it up to --timeout-s")
    ap.add_argument("--std-accuracy", type=positive_float, default=TARGET_REL_ERR,
                    help="relative 1-sigma statistical error asked of each std in the summary (default "
                    f"{TARGET_REL_ERR}); the summary says when the record is too short for it")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.composed_alias:
        print("skewwind run: --composed is deprecated, use --in-process", file=sys.stderr)
        args.in_process = True
    try:
        from threadpoolctl import threadpool_limits  # lazy: optional dependency (ImportError below)

        threadpool_limits(1)
    except ImportError:  # optional: the environment variables above do the same before numpy loads
        pass
    try:
        cfg = load_twin_config(args.config or None)
        over = {}
        if args.duration is not None:
            over["duration"] = float(args.duration)
        if args.spinup is not None:
            over["spinup"] = float(args.spinup)
        if args.seed is not None:
            over["seed"] = int(args.seed)
        if args.aero_mode:
            over["aero_mode"] = args.aero_mode
        cfg = cfg.replace(**over) if over else cfg
        try:  # a missing or bad bridge file is named here, not by four refusing nodes
            load_bridge(cfg.bridge)
        except ValueError as exc:
            raise ConfigError(cfg.source, "twin.bridge", cfg.bridge, one_line(exc)) from None
    except ValueError as exc:
        return report("skewwind run", exc)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    if args.in_process:
        print("skewwind run: in-process (all stages in this process, no ROS)", file=sys.stderr)
        twin = Twin(cfg)
        prog = Progress(cfg, cfg.n_steps)
        rec = twin.run(progress=prog)
        prog(cfg.n_steps, force=True)
    else:
        # the nodes read the config from a file: write the effective one next to the outputs
        eff = out / "twin_effective.yaml"
        _write_cfg(cfg, eff)
        rec = _run_lockstep(cfg, str(eff), args, out)
    wall = time.monotonic() - t0
    sm = summary(rec, cfg, args.std_accuracy)
    sm["wall_s"] = wall
    sm["real_time_factor"] = cfg.n_steps * cfg.dt / wall
    sm["mode"] = "in-process" if args.in_process else "lockstep, separate node processes"
    print_summary(sm, cfg)
    files = plots(rec, cfg, out)
    (out / "summary.json").write_text(json.dumps(sm, indent=1, default=float))
    np.savez_compressed(out / "record.npz", t=rec.t, sensors=rec.sensors, anemometers=rec.anemometers,
                        sensor_ids=rec.sensor_ids, anemometer_ids=rec.anemometer_ids, n_spinup=rec.n_spinup)
    print(f"\n   {sm['mode']}: {cfg.n_steps * cfg.dt:.0f} s simulated in {wall:.1f} s wall "
          f"({sm['real_time_factor']:.0f}x real time)")
    print(f"   outputs in {out}: " + ", ".join(p.name for p in files) + ", summary.json, record.npz"
          + ("" if args.in_process else ", logs/"))
    return 0


def _write_cfg(cfg: TwinConfig, path: Path) -> None:
    d = {"twin": {"bridge": cfg.bridge, "sample_rate_hz": 1.0 / cfg.dt, "duration_s": cfg.duration,
                  "spinup_s": cfg.spinup, "seed": cfg.seed, "block_size": cfg.block_size,
                  "n_modes": cfg.n_modes, "stream_hop_s": cfg.stream_hop_s,
                  "aero": {"mode": cfg.aero.mode, "model": cfg.aero.model},
                  "flutter": {"warn_margin": cfg.flutter.warn_margin,
                              "error_margin": cfg.flutter.error_margin,
                              "min_speed_mps": cfg.flutter.min_speed_mps, "window_s": cfg.flutter.window_s,
                              "measured_method": cfg.flutter.measured_method}},
         "wind": cfg.wind}
    path.write_text(yaml.safe_dump(d, sort_keys=False))


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
