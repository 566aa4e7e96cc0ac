"""Studies: config validation, deterministic keys/seeds, the store (resume, refusal, atomicity), failures,
long-term statistics against a closed form and Monte Carlo, serial vs LocalCluster with a killed worker."""

from __future__ import annotations

import json
import math
import os
import signal

import numpy as np
import pytest
from scipy import optimize, special

from skewwind_ros.configkit import ConfigError
from skewwind_ros.structure import SeparationSpectra
from skewwind_ros.studies import Store, StoreMismatchError, model, run_study, study_from_mapping, study_report
from skewwind_ros.studies.longterm import (
    YEAR_S,
    Climate,
    ResponseModel,
    Sector,
    iform_value,
    monte_carlo_exceedance,
    n_year_value,
)

CLIMATE = {"sectors": [{"direction_deg": 0.0, "width_deg": 180.0, "probability": 0.6, "k": 2.0,
                        "A_mps": 10.0},
                       {"direction_deg": 180.0, "width_deg": 180.0, "probability": 0.4, "k": 2.0,
                        "A_mps": 8.0}]}


def small(**over):
    """A small study: the Bergsoysund bridge with 2 modes, 3 directions x 2 speeds (cheap cases)."""
    d = {"study": {"name": "t", "seed": 5, "n_modes": 2, "flutter": False},
         "grid": {"bridge": ["bergsoysund"], "U_mps": [20.0, 30.0], "direction_deg": [0.0, 20.0, 180.0],
                  "approach": ["3d"]},
         "climate": CLIMATE}
    for k, v in over.items():
        d[k] = {**d.get(k, {}), **v} if isinstance(v, dict) else v
    return d


# ------------------------------------------------------------------------------------------ config
def test_unknown_key_has_did_you_mean_and_bounds_are_checked():
    with pytest.raises(ConfigError, match=r"grid.U_mp.*did you mean 'U_mps'"):
        study_from_mapping(small(grid={"U_mp": [1.0]}))
    with pytest.raises(ConfigError, match=r"grid.U_mps.*must be <= 150 m/s"):
        study_from_mapping(small(grid={"U_mps": [500.0]}))
    with pytest.raises(ConfigError, match="the study has no cases"):
        study_from_mapping(small(grid={"direction_deg": []}))
    with pytest.raises(ConfigError, match="direction outside the climate"):
        study_from_mapping(small(climate={"sectors": [{**CLIMATE["sectors"][0], "probability": 1.0,
                                                       "width_deg": 90.0}]}))
    with pytest.raises(ConfigError, match="must sum to 1"):
        study_from_mapping(small(climate={"sectors": [{**CLIMATE["sectors"][0], "probability": 0.5}]}))


def test_case_keys_and_seeds_do_not_depend_on_the_order():
    a = study_from_mapping(small())
    b = study_from_mapping(small(grid={"U_mps": [30.0, 20.0], "direction_deg": [180.0, 20.0, 0.0]}))
    assert {(c.key, c.seed) for c in a.cases} == {(c.key, c.seed) for c in b.cases}
    assert len({c.seed for c in a.cases}) == len(a.cases)
    c = study_from_mapping(small(study={"seed": 6}))
    assert {x.key for x in c.cases} == {x.key for x in a.cases}  # the key is the case, the seed the study's
    assert not {x.seed for x in c.cases} & {x.seed for x in a.cases}
    assert c.config_hash != a.config_hash


def test_events_csv(tmp_path):
    (tmp_path / "ev.csv").write_text("U_mps,direction_deg,I_u\n25,10,0.12\n31,200,0.1\n")
    s = study_from_mapping(small(events="ev.csv"), base_dir=tmp_path)
    assert sorted((c.U_mps, c.direction_deg) for c in s.cases) == [(25.0, 10.0), (31.0, 200.0)]
    (tmp_path / "bad.csv").write_text("U_mps,direction_deg\n25,10\n")
    with pytest.raises(ConfigError, match=r"missing column\(s\) \['I_u'\]"):
        study_from_mapping(small(events="bad.csv"), base_dir=tmp_path)


# ------------------------------------------------------------------------------------------ store
def _arrays(store):
    return {k: store.read(k)[1] for k in sorted(store.done_keys())}


def test_serial_run_resume_refusal_and_failure(tmp_path):
    spec = study_from_mapping(small(grid={"bridge": ["bergsoysund", "nosuch_bridge"]}, climate=None))
    store = Store.open(tmp_path / "s", spec)
    (store.cases_dir / ".tmp-x.npz-1").write_bytes(b"half")  # an interrupted write
    store = Store.open(tmp_path / "s", spec)
    assert not list(store.cases_dir.glob(".tmp-*"))
    s = run_study(spec, store, serial=True)
    assert (s.done, s.failed) == (6, 6)  # the unknown bridge fails case by case, the others go on
    assert all("nosuch_bridge" in f["error"] for f in store.failures())
    meta, arr = store.read(sorted(store.done_keys())[0])
    assert meta["config_hash"] == spec.config_hash and meta["code_version"] and meta["seed"] is not None
    assert arr["std_nodes"].shape[1] == 6 and 0 <= float(arr["err_z"]) < 0.05
    before = _arrays(store)
    s2 = run_study(spec, Store.open(tmp_path / "s", spec), serial=True)
    assert (s2.skipped, s2.done, s2.failed) == (6, 0, 6)  # stored cases skipped, failed ones retried
    assert _arrays(store).keys() == before.keys()
    idx = json.loads((tmp_path / "s" / "index.json").read_text())
    assert len(idx["rows"]) == 6
    other = study_from_mapping(small(study={"seed": 9}))
    with pytest.raises(StoreMismatchError, match="store of another study"):
        Store.open(tmp_path / "s", other)


def _assert_same_to_round_off(store_a, store_b, spec) -> None:
    """Every case of ``spec`` in both stores, every array equal to 1e-12 relative (the grid's error
    estimates, differences of near-equal integrals, to 1e-14 absolute)."""
    a, b = _arrays(store_a), _arrays(store_b)
    assert a.keys() == b.keys() == {c.key for c in spec.cases}
    for k in a:
        for name, x in b[k].items():
            atol = 1e-14 if "err" in name else 1e-12 * np.abs(x).max() if np.ndim(x) else 0.0
            np.testing.assert_allclose(a[k][name], x, rtol=1e-12, atol=atol, err_msg=f"{k} {name}")


def test_separation_path_equals_the_dense_blocks(tmp_path, monkeypatch):
    """The FD cases take eq. 139 as a sum over the girder's separation classes (SeparationSpectra); the
    stored results equal those of the dense n_el x n_el blocks to 1e-12 relative (the grid's error
    estimates, a difference of two near-equal integrals, to 1e-14 absolute; nodal arrays to 1e-12 of their
    largest entry where an entry is ~0)."""
    spec = study_from_mapping(small(grid={"approach": ["3d", "2d"]}, climate=None))
    pl, case = spec.payload(), spec.cases[0]
    S = model._spectra(case.bridge, 2, case.U_mps, case.I_u, pl["turbulence"], n_f=200)
    assert isinstance(S, SeparationSpectra) and S.n_classes < S.n_el ** 2 / 4
    f = np.linspace(0.01, 0.5, 7)
    dense = model._spectra(case.bridge, 2, case.U_mps, case.I_u, pl["turbulence"])
    assert not isinstance(dense, SeparationSpectra)
    assert np.array_equal(S(f), dense(f))  # the same blocks, element by element
    sep_store = Store.open(tmp_path / "sep", spec)
    assert run_study(spec, sep_store, serial=True).done == len(spec.cases)
    monkeypatch.setattr(model, "_classes", lambda *a: None)  # the girder does not qualify: dense blocks
    dense_store = Store.open(tmp_path / "dense", spec)
    assert run_study(spec, dense_store, serial=True).done == len(spec.cases)
    _assert_same_to_round_off(sep_store, dense_store, spec)


def test_cached_unit_basis_equals_the_per_case_basis_and_is_built_once_per_direction(tmp_path, monkeypatch):
    """Each worker builds the separation basis once per (bridge, approach, direction) at U = 1 m/s and a
    case scales it by U^2 (A_b linear in U, eq. 51; M quadratic in A_b, eq. 139): the stored results equal
    those of the basis rebuilt by every case to 1e-12 relative (measured <= 8e-14 on the default bridge; not
    bit for bit: U^2 (v M(1)) is not rounded as v M(U)), the grid's error estimates to 1e-14 absolute."""
    from skewwind_ros.structure import separation

    spec = study_from_mapping(small(grid={"approach": ["3d", "2d"]}, climate=None))
    built = []
    real = separation.modal_basis
    monkeypatch.setattr(separation, "modal_basis", lambda *a: built.append(1) or real(*a))
    model.unit_separation_basis.cache_clear()
    cached = Store.open(tmp_path / "cached", spec)
    assert run_study(spec, cached, serial=True, batch_size=4).done == len(spec.cases)
    n_dirs = len({(c.approach, c.direction_deg) for c in spec.cases})
    assert len(built) == n_dirs < len(spec.cases)  # once per (approach, direction), not per case
    monkeypatch.setattr(model, "unit_separation_basis", lambda *a: None)  # the basis of every case
    per_case = Store.open(tmp_path / "per_case", spec)
    assert run_study(spec, per_case, serial=True).done == len(spec.cases)
    assert len(built) == n_dirs + len(spec.cases)
    _assert_same_to_round_off(cached, per_case, spec)


def test_report_has_longterm_and_ratio(tmp_path):
    spec = study_from_mapping(small(grid={"approach": ["3d", "2d"]}))
    store = Store.open(tmp_path / "r", spec)
    run_study(spec, store, serial=True)
    text = study_report(spec, store)
    assert "3D / 2D+1D ratio of sigma_z" in text
    assert "50-year z [m]" in text and "IFORM" in text
    from skewwind_ros.studies.plots import plot_study

    names = sorted(p.name for p in plot_study(spec, store, tmp_path / "png"))
    assert names == ["map_bergsoysund_2d.png", "map_bergsoysund_3d.png", "polar_bergsoysund.png",
                     "return_period.png"]


# ------------------------------------------------------------------------------------------ long term
def test_longterm_against_closed_form():
    """Rayleigh short-term (one peak per period), sigma = a U, Weibull k = 2: P(X > x) = z K1(z),
    z = sqrt(2) x / (a A) (int_0^inf exp(-c/t - b t) dt = 2 sqrt(c/b) K1(2 sqrt(bc)))."""
    a, A, T = 0.01, 10.0, 600.0
    U = np.array([5.0, 10.0, 40.0])
    m = ResponseModel([0.0], U, [a * U], [[0.2, 0.2, 0.2]])
    clim = Climate((Sector(0.0, 360.0, 1.0, 2.0, A),))
    for N in (1.0, 50.0):
        p = T / (N * YEAR_S)
        zN = optimize.brentq(lambda z, p=p: z * special.k1(z) - p, 1e-6, 200.0, xtol=1e-14)
        exact = zN * a * A / math.sqrt(2.0)
        x, share = n_year_value(N, m, clim, T, "rayleigh")
        assert x == pytest.approx(exact, rel=2e-4)
        assert share == pytest.approx([1.0])


def test_longterm_against_monte_carlo_and_iform():
    clim = Climate((Sector(0.0, 180.0, 0.7, 2.0, 10.0), Sector(180.0, 180.0, 0.3, 2.5, 12.0)))
    U = np.array([10.0, 20.0, 30.0, 40.0])
    m = ResponseModel([0.0, 180.0], U, [0.002 * U**2.2, 0.001 * U**2.5], [[0.1, 0.12, 0.13, 0.14]] * 2)
    T = 600.0
    N = 0.02  # a return period with p = 1/(N yr/T) ~ 1e-2: enough Monte Carlo hits
    x, share = n_year_value(N, m, clim, T)
    p = T / (N * YEAR_S)
    est, se = monte_carlo_exceedance(x, m, clim, T, 200_000, seed=1)
    assert abs(est - p) < 4 * se
    xi, per_dir = iform_value(N, m, clim, T)
    assert xi == pytest.approx(per_dir.max())
    assert 0.8 * x < xi < 1.3 * x  # IFORM is an approximation of the same N-year value
    assert share.sum() == pytest.approx(1.0)


# ------------------------------------------------------------------------------------------ cluster
def test_serial_and_local_cluster_are_bit_identical_with_a_killed_worker(tmp_path):
    pytest.importorskip("distributed")
    spec = study_from_mapping(small(grid={"U_mps": [15.0, 20.0, 25.0, 30.0, 35.0, 40.0],
                                          "bridge": ["bergsoysund", "nosuch_bridge"]}, climate=None))
    ser = Store.open(tmp_path / "serial", spec)
    run_study(spec, ser, serial=True)
    dist = Store.open(tmp_path / "dist", spec)
    pids, killed = [], []

    def progress(done, failed):  # after the first stored batch, with the others pending: kill -9 a worker
        if done >= 1 and not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    seen = {}

    def on_client(client):
        pids.extend(client.run(os.getpid).values())
        seen.update(client.run(_worker_state))

    s = run_study(spec, dist, n_workers=2, progress=progress, on_client=on_client,
                  compute_while_starting=False)  # (else the client may compute all before a worker is up)
    assert killed and len(pids) == 2 and s.client_done == 0
    # each worker its own session (CPU share under autogroup), Dask's trim threshold not in its environment
    assert sorted(seen.values()) == sorted((p, None) for p in pids), seen
    n_bad = sum(c.bridge == "nosuch_bridge" for c in spec.cases)
    assert s.failed == n_bad and s.done == len(spec.cases) - n_bad  # failing cases recorded, the rest done
    assert {f["key"] for f in dist.failures()} == {c.key for c in spec.cases if c.bridge == "nosuch_bridge"}
    assert all("nosuch_bridge" in f["error"] for f in dist.failures())
    a, b = _arrays(ser), _arrays(dist)
    assert a.keys() == b.keys() and len(a) == len(spec.cases) - n_bad
    for k in a:
        for name in a[k]:
            assert np.array_equal(a[k][name], b[k][name]), (k, name)


def test_cases_computed_while_the_cluster_starts_are_the_serial_ones(tmp_path):
    """The client computes batches while the embedded LocalCluster starts (an idle core otherwise), then
    hands the rest to the workers: every case once, bit-identical to the serial run."""
    pytest.importorskip("distributed")
    spec = study_from_mapping(small(grid={"U_mps": [15.0, 20.0, 25.0, 30.0, 35.0, 40.0]}, climate=None))
    ser = Store.open(tmp_path / "serial", spec)
    run_study(spec, ser, serial=True)
    dist = Store.open(tmp_path / "dist", spec)
    s = run_study(spec, dist, n_workers=2, batch_size=4)
    assert s.client_done >= 1 and s.done == len(spec.cases) and s.failed == 0  # begun before the start ends
    assert s.client_task_s > 0 and s.task_cpu_s > 0
    a, b = _arrays(ser), _arrays(dist)
    assert a.keys() == b.keys() == {c.key for c in spec.cases}
    assert all(np.array_equal(a[k][n], b[k][n]) for k in a for n in a[k])


def test_two_cluster_runs_in_a_fresh_process(tmp_path):
    """A second embedded cluster in the same process (the Python API): Dask's config intact after the
    first (it lost its "distributed" section when distributed was first imported inside the engine's
    config.set, and the second cluster failed with KeyError 'comm')."""
    pytest.importorskip("distributed")
    import subprocess
    import sys

    code = ("import sys\n"
            "from skewwind_ros.studies import Store, run_study, study_from_mapping\n"
            "if __name__ == '__main__':\n"
            "    spec = study_from_mapping({'study': {'n_modes': 2, 'flutter': False}, 'grid': {'bridge': "
            "['bergsoysund'], 'U_mps': [20.0], 'direction_deg': [0.0, 20.0]}})\n"
            "    for i in range(2):\n"
            "        s = run_study(spec, Store.open(sys.argv[1] + str(i), spec), n_workers=1, "
            "compute_while_starting=False)\n"
            "        assert s.done == 2, s\n"
            "    print('two runs ok')\n")
    f = tmp_path / "two.py"
    f.write_text(code)
    r = subprocess.run([sys.executable, str(f), str(tmp_path / "s")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and "two runs ok" in r.stdout, r.stderr[-2000:]


_QUIET = """
import asyncio, os, signal, sys
from distributed.scheduler import Scheduler
from skewwind_ros.studies import Store, run_study, study_from_mapping

_init = Scheduler.__init__


def _slow_heartbeat_replies(self, *a, **k):
    # the scheduler answers a worker's heartbeat after 2 s (it shares the client's process: under load it
    # answers late). A worker heartbeats every 0.5 s once the last one was answered: a heartbeat of each
    # worker is in flight ~90 % of the time, so one of the two is in flight at the close in ~99 % of runs
    _init(self, *a, **k)
    reply = self.handlers["heartbeat_worker"]

    async def slow(**kw):
        await asyncio.sleep(2.0)
        return reply(**kw)
    self.handlers["heartbeat_worker"] = slow


Scheduler.__init__ = _slow_heartbeat_replies
if __name__ == "__main__":
    # a test run in a background job (`cmd &` without job control) starts with SIGINT ignored, and Python
    # then installs no KeyboardInterrupt handler: this script plays the terminal's foreground process
    signal.signal(signal.SIGINT, signal.default_int_handler)
    spec = study_from_mapping({"study": {"n_modes": 2, "flutter": False}, "grid": {"bridge": ["bergsoysund"],
                               "U_mps": [20.0, 30.0], "direction_deg": [0.0, 20.0, 180.0]}})
    pids, killed = [], []

    def progress(done, failed):
        if sys.argv[2] == "kill" and done >= 1 and not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])
        if sys.argv[2] == "ctrl-c" and done >= 1 and not killed:  # while the cluster starts, mostly
            killed.append(0)
            os.killpg(os.getpgid(0), signal.SIGINT)  # a Ctrl-C: the foreground process group (own session)

    interrupt = sys.argv[2] == "ctrl-c"
    if interrupt:
        try:
            run_study(spec, Store.open(sys.argv[1], spec), n_workers=2, batch_size=4, progress=progress)
        except KeyboardInterrupt:
            print("interrupted")
        progress = None
    s = run_study(spec, Store.open(sys.argv[1], spec), n_workers=2, batch_size=1, progress=progress,
                  on_client=lambda c: pids.extend(c.run(os.getpid).values()), compute_while_starting=False)
    print("done", s.skipped + s.done, "failed", s.failed, "killed", len(killed))
"""


@pytest.mark.parametrize("kill", ["none", "kill", "ctrl-c"])
def test_cluster_shutdown_is_quiet(tmp_path, kill):
    """A study on the embedded cluster ends without an ERROR or a traceback on stderr, also with a worker
    killed (-9) mid-study, and on Ctrl-C (SIGINT to the process group, mostly while the cluster starts; then
    resumed), while a heartbeat of a worker is in flight at the close (the scheduler made slow to
    answer): each worker logged "ERROR Failed to communicate with scheduler during heartbeat" with a
    CommClosedError traceback when Dask's Worker.close closed its connections under that heartbeat, and
    after the kill the scheduler "ERROR Couldn't gather keys" of the lost worker's batch; the Ctrl-C killed
    the forkserver in its preload: "ERROR Failed to start process", EOFError). The lost worker
    is reported once, in one line with the reason."""
    pytest.importorskip("distributed")
    import subprocess
    import sys

    f = tmp_path / "quiet.py"
    f.write_text(_QUIET)
    r = subprocess.run([sys.executable, str(f), str(tmp_path / "s"), kill], capture_output=True, text=True,
                       timeout=300, start_new_session=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"done 6 failed 0 killed {int(kill != 'none')}" in r.stdout, (r.stdout, r.stderr[-3000:])
    assert ("interrupted" in r.stdout) == (kill == "ctrl-c"), r.stdout  # then resumed: the store complete
    noise = [ln for ln in r.stderr.splitlines() if "Traceback" in ln or "ERROR" in ln]
    assert not noise, r.stderr[-3000:]
    lost = [ln for ln in r.stderr.splitlines() if " lost (" in ln]  # a lost worker: one line, the reason
    assert len(lost) == (kill == "kill") and all("its connection broke" in ln for ln in lost), r.stderr


def _worker_state():
    return os.getsid(0), os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_interrupt_then_resume_is_complete_and_identical(tmp_path):
    spec = study_from_mapping(small())
    ref = Store.open(tmp_path / "ref", spec)
    run_study(spec, ref, serial=True)
    st = Store.open(tmp_path / "st", spec)

    def ctrl_c(done, failed):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(spec, st, serial=True, progress=ctrl_c)
    assert len(st.done_keys()) == 2
    s = run_study(spec, Store.open(tmp_path / "st", spec), serial=True)
    assert (s.skipped, s.done) == (2, len(spec.cases) - 2)
    a, b = _arrays(ref), _arrays(st)
    assert a.keys() == b.keys()
    assert all(np.array_equal(a[k][n], b[k][n]) for k in a for n in a[k])


@pytest.mark.parametrize("name", ["demo", "polar", "td_check"])
def test_shipped_studies_are_valid(name):
    from skewwind_ros.configkit import share_path
    from skewwind_ros.studies import load_study

    spec = load_study(share_path(f"config/studies/{name}.yaml"))
    assert spec.cases and spec.climate is not None


def test_full_disk_stops_the_run_cleanly(tmp_path, monkeypatch):
    import errno

    from skewwind_ros.studies import store as store_mod
    from skewwind_ros.studies.store import StoreWriteError

    spec = study_from_mapping(small())
    st = Store.open(tmp_path / "d", spec)
    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) > 2:  # two shards (of two cases each) fit, then the disk is full
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(store_mod.os, "replace", replace)
    with pytest.raises(StoreWriteError, match="No space left on device"):
        run_study(spec, st, serial=True, batch_size=2)
    assert len(st.done_keys()) == 4 and not list(st.cases_dir.glob(".tmp-*"))
    monkeypatch.setattr(store_mod.os, "replace", real)
    s = run_study(spec, Store.open(tmp_path / "d", spec), serial=True)
    assert (s.skipped, s.done) == (4, len(spec.cases) - 4)


def test_cli_run_status_report(tmp_path, capsys):
    import yaml

    from skewwind_ros.cli.main import main

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(small(grid={"approach": ["3d", "2d"]})))
    store = str(tmp_path / "s.store")
    assert main(["study", "run", str(f), "--serial", "--store", store]) == 0
    out = capsys.readouterr()
    assert "12 done, 0 failed, 0 skipped" in out.out and "12/12 tasks" in out.err  # the progress line
    assert main(["study", "status", str(f), "--store", store]) == 0
    assert "12/12 tasks stored, 0 failed, 0 to do" in capsys.readouterr().out
    assert main(["study", "report", str(f), "--store", store, "--png", str(tmp_path / "png")]) == 0
    out = capsys.readouterr().out
    assert "3D / 2D+1D ratio" in out and "figure:" in out


def test_td_case_by_the_in_process_twin_agrees_with_fd_within_its_statistical_error(tmp_path):
    """A TD case (grid domain td) runs the twin in-process; its sigma carries the statistical error of a
    finite record (structure/uncertainty.py) and agrees with the FD case of the same parameters within it."""
    spec = study_from_mapping(small(study={"td_duration_s": 400.0, "td_spinup_s": 60.0},
                                    grid={"U_mps": [30.0], "direction_deg": [20.0], "domain": ["fd", "td"]},
                                    climate=None))
    assert sorted(c.domain for c in spec.cases) == ["fd", "td"]
    fd_only = study_from_mapping(small(grid={"U_mps": [30.0], "direction_deg": [20.0]}, climate=None))
    assert {c.key for c in fd_only.cases} < {c.key for c in spec.cases}  # FD keys unchanged by TD cases
    store = Store.open(tmp_path / "td", spec)
    s = run_study(spec, store, serial=True)
    assert (s.done, s.failed) == (2, 0)
    rows = {r.get("domain", "fd"): r for r in store.consolidate()}
    td, fd = rows["td"], rows["fd"]
    for q in ("y", "z", "rx"):
        assert 0.01 < td[f"err_{q}"] < 0.5  # a statistical error of a 400 s record, not a grid error
        assert abs(td[f"sigma_{q}"] / fd[f"sigma_{q}"] - 1) < 3 * td[f"err_{q}"] + 3 * fd[f"err_{q}"], q
    meta, arr = store.read(td["key"])
    assert arr["std_nodes_yzrx"].shape[1] == 3
    assert arr["std_stat_rel_err"].shape == arr["std_nodes_yzrx"].shape
    # a NaN relative error only where the node does not move (the supports: std exactly 0), named so
    nan = np.isnan(arr["std_stat_rel_err"])
    assert np.array_equal(nan, arr["std_fixed"]) and nan[[0, -1]].all() and not nan[1:-1].any()
    assert np.all(arr["std_nodes_yzrx"][nan] == 0.0)
    assert "TD cases (in-process twin)" in study_report(spec, store)
    again = Store.open(tmp_path / "td2", spec)  # the seed comes from the key: a rerun is bit-identical
    run_study(spec, again, serial=True)
    b = again.read(td["key"])[1]
    assert all(np.array_equal(arr[n], b[n], equal_nan=True) for n in arr)


def test_bad_td_settings_are_refused_or_recorded(tmp_path):
    with pytest.raises(ConfigError, match=r"grid.domain.*must be one of \['fd', 'td'\]"):
        study_from_mapping(small(grid={"domain": ["xd"]}))
    with pytest.raises(ConfigError, match=r"study.td_aero"):
        study_from_mapping(small(study={"td_aero": "quadratic"}))
    # a sample rate the wind refuses (variance above Nyquist): the case fails with that reason, the FD goes on
    spec = study_from_mapping(small(study={"td_sample_rate_hz": 1.0, "td_duration_s": 100.0},
                                    grid={"U_mps": [30.0], "direction_deg": [20.0], "domain": ["fd", "td"]},
                                    climate=None))
    store = Store.open(tmp_path / "b", spec)
    s = run_study(spec, store, serial=True)
    assert (s.done, s.failed) == (1, 1)
    [f] = store.failures()
    assert f["key"].startswith("td3d-") and "Nyquist" in f["error"]


def test_nonlinear_aero_axis_of_td_cases_serial_equals_cluster_and_differs_from_linear(tmp_path):
    """grid.aero: linear and non-linear TD cases of the same parameters (the twin's two aero modes): both
    run, the non-linear one differs from the linear one, and serial and 2-worker cluster runs are
    bit-identical (the seed comes from the key)."""
    pytest.importorskip("distributed")
    spec = study_from_mapping(small(study={"td_duration_s": 60.0, "td_spinup_s": 20.0},
                                    grid={"U_mps": [30.0], "direction_deg": [20.0], "domain": ["td"],
                                          "aero": ["linear", "nonlinear"]}, climate=None))
    assert sorted(c.aero for c in spec.cases) == ["linear", "nonlinear"]
    assert len({c.key for c in spec.cases}) == 2 and len({c.seed for c in spec.cases}) == 2
    ser = Store.open(tmp_path / "serial", spec)
    s = run_study(spec, ser, serial=True)
    assert (s.done, s.failed) == (2, 0), ser.failures()
    dist = Store.open(tmp_path / "dist", spec)
    d = run_study(spec, dist, n_workers=2, batch_size=1, compute_while_starting=False)
    assert (d.done, d.failed, d.client_done) == (2, 0, 0)
    a, b = _arrays(ser), _arrays(dist)
    assert a.keys() == b.keys()
    assert all(np.array_equal(a[k][n], b[k][n], equal_nan=True) for k in a for n in a[k])
    by = {c.aero: a[c.key] for c in spec.cases}
    lin, non = by["linear"]["std_nodes_yzrx"], by["nonlinear"]["std_nodes_yzrx"]
    assert np.all(np.isfinite(non)) and non.max() > 0 and not np.array_equal(lin, non)
    assert np.max(np.abs(non - lin)) > 1e-6 * np.max(np.abs(lin))
    assert {r["aero"] for r in ser.consolidate()} == {"linear", "nonlinear"}


def test_bad_aero_axis_is_refused():
    with pytest.raises(ConfigError, match=r"grid.aero.*non-linear FD case.*linear by definition"):
        study_from_mapping(small(grid={"aero": ["linear", "nonlinear"]}))
    with pytest.raises(ConfigError, match=r"grid.aero.*must be one of \['linear', 'nonlinear'\]"):
        study_from_mapping(small(grid={"domain": ["td"], "aero": ["quadratic"]}))
    with pytest.raises(ConfigError, match=r"non-linear TD cases are 3D only"):
        study_from_mapping(small(grid={"domain": ["td"], "aero": ["nonlinear"], "approach": ["3d", "2d"]}))
    with pytest.raises(ConfigError, match=r"study.td_aero.*in one place"):
        study_from_mapping(small(study={"td_aero": "linear"}, grid={"domain": ["td"], "aero": ["linear"]}))
    # FD cases keep their keys with an aero axis (FD is linear: the axis names TD cases only)
    fd = study_from_mapping(small(climate=None))
    both = study_from_mapping(small(grid={"domain": ["fd", "td"], "aero": ["linear"]}, climate=None))
    assert {c.key for c in fd.cases} < {c.key for c in both.cases}
    # a TD study without the axis keeps its keys and hash (study.td_aero for all its TD cases)
    old = study_from_mapping(small(grid={"domain": ["td"]}, climate=None))
    assert all(c.aero is None and "aero" not in c.params() for c in old.cases)


def test_store_batches_no_double_write_old_layout_and_unreadable_shard(tmp_path):
    spec = study_from_mapping(small(climate=None))
    st = Store.open(tmp_path / "s", spec)
    run_study(spec, st, serial=True, batch_size=4)
    assert len(list(st.cases_dir.glob("*.npz"))) == 2 and len(st.done_keys()) == 6  # 6 cases in 4 + 2
    c = spec.cases[0]
    meta, arr = st.read(c.key)
    assert st.write_many([(c, arr, 0.0, c.seed)]) == 0  # a key already stored is never written again
    assert len(list(st.cases_dir.glob("*.npz"))) == 2
    with pytest.raises(ValueError, match="a case key twice"):
        st.write_many([(_fresh(c), arr, 0.0, 1), (_fresh(c), arr, 0.0, 1)])
    # a shard of the first layout (one case, member "meta", named by its key) is read as before
    old = Store.open(tmp_path / "old", spec)
    np.savez(old.cases_dir / f"{c.key}.npz", meta=np.array(json.dumps(meta)), **arr)
    old = Store.open(tmp_path / "old", spec)
    assert old.done_keys() == {c.key} and np.array_equal(old.read(c.key)[1]["std_nodes"], arr["std_nodes"])
    assert run_study(spec, old, serial=True).skipped == 1
    (st.cases_dir / "s-broken.npz").write_bytes(b"PK not a zip")
    with pytest.raises(ValueError, match="s-broken.npz: unreadable store shard"):
        Store.open(tmp_path / "s", spec)


def test_index_from_the_rows_written_equals_the_index_read_back(tmp_path):
    """consolidate keeps the rows of the shards it wrote (not read back): the same index.json, byte for byte,
    as a fresh Store reading every shard; a shard added by another process is read."""
    spec = study_from_mapping(small(grid={"approach": ["3d", "2d"]}, climate=None))
    st = Store.open(tmp_path / "s", spec)
    run_study(spec, st, serial=True, batch_size=4)
    written = (tmp_path / "s" / "index.json").read_bytes()
    assert len(Store.open(tmp_path / "s", spec).consolidate()) == len(spec.cases)
    assert (tmp_path / "s" / "index.json").read_bytes() == written
    other = Store.open(tmp_path / "s", spec)
    c = spec.cases[0]
    meta, arr = other.read(c.key)
    part = Store.open(tmp_path / "p", spec)
    part.write_many([(c, arr, 0.0, c.seed)])
    part.consolidate()
    for p in (tmp_path / "s" / "cases").glob("*.npz"):
        if p.name not in {q.name for q in part.cases_dir.glob("*.npz")}:
            (part.cases_dir / p.name).write_bytes(p.read_bytes())  # written by "another process"
    assert len(part.consolidate()) == len(spec.cases)
    assert json.loads((tmp_path / "p" / "index.json").read_bytes())["rows"] == json.loads(written)["rows"]


def test_batches_keep_a_directions_cases_together():
    """A batch does not split a direction's cases where they fit in one (a split group may go to two
    workers, each building its unit bases); every task once, in order; larger groups fill whole batches."""
    from skewwind_ros.studies.engine import _batches, _tasks

    spec = study_from_mapping(small(grid={"U_mps": [15.0, 20.0, 25.0], "approach": ["3d", "2d"]}))
    class Empty:
        def done_keys(self):
            return set()

    todo, _ = _tasks(spec, Empty())
    for size in (1, 2, 3, 4, 7, 100):
        b = _batches(todo, size)
        assert [t.key for x in b for t in x] == [t.key for t in todo] and max(map(len, b)) <= size
        where = {}
        for i, x in enumerate(b):
            for t in x:
                if not t.key.startswith("flutter-"):
                    where.setdefault((t.approach, t.direction_deg), set()).add(i)
        assert all(len(v) == (1 if size >= 3 else -(-3 // size)) for v in where.values()), (size, where)


def _fresh(case):
    from dataclasses import replace

    return replace(case, key="3d-0000000000000000")


def test_worker_of_another_code_version_computes_nothing():
    from skewwind_ros.studies.model import run_batch

    spec = study_from_mapping(small(climate=None))
    outs = run_batch({**spec.payload(), "code_version": "0.0.0+other"}, list(spec.cases[:2]))
    assert [o["ok"] for o in outs] == [False, False]
    assert all("differs from the client's 0.0.0+other" in o["error"] for o in outs)


def test_cli_full_disk_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    import errno

    import yaml

    from skewwind_ros.cli.main import main
    from skewwind_ros.studies import store as store_mod

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(small(climate=None)))
    real = os.replace

    def replace(src, dst):
        if "cases" in str(dst):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(store_mod.os, "replace", replace)
    assert main(["study", "run", str(f), "--serial", "--store", str(tmp_path / "s.store")]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip() and not ln.startswith("  ")]
    assert len(err) == 1 and "No space left on device" in err[0] and "rerun to resume" in err[0], err


@pytest.mark.parametrize("lost", [True, False])
def test_a_gather_error_before_the_loss_is_held_until_the_loss_explains_it(lost):
    """The scheduler may log "Couldn't gather keys" before it removes the killed worker (CI: the quiet-kill
    test printed it): the record is held; the loss drops it; with no loss it is logged at detach."""
    import io
    import logging

    from skewwind_ros.studies.engine import _WorkerWatch

    logger = logging.getLogger("distributed.scheduler")
    got: list[str] = []
    h = logging.Handler()
    h.emit = lambda rec: got.append(rec.getMessage())
    logger.addHandler(h)
    try:
        w = _WorkerWatch(stream=io.StringIO())
        w._logger = logger
        logger.addFilter(w)
        logger.error("Couldn't gather keys: {'batch-1': 'memory'}")
        assert got == []  # held
        if lost:
            w.removed("tcp://127.0.0.1:1", "handle-worker-cleanup-1.5")
            assert "lost" in w.stream.getvalue()
        w.detach()
        assert got == ([] if lost else ["Couldn't gather keys: {'batch-1': 'memory'}"])
    finally:
        logger.removeHandler(h)
