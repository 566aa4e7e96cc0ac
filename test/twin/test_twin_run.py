"""`skewwind run`: the main job end to end (short storm), lockstep with node processes and in-process."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from cli_helpers import cli_in_process
import pytest


def _run(args, env, timeout):
    return subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", "run", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.ros
@pytest.mark.timeout(180)
def test_run_lockstep_short_storm(ros_env, tmp_path):
    out = tmp_path / "out"
    r = _run(["--duration", "20", "--spinup", "5", "--out", str(out)], ros_env, 170)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "wave loads are NOT modelled" in r.stdout
    assert f"outputs in {out}" in r.stdout
    sm = json.loads((out / "summary.json").read_text())
    assert sm["duration_s"] == pytest.approx(20.0) and sm["mode"].startswith("lockstep")
    assert {"A1W", "A7", "G1", "G3"} <= set(sm["sensors"])
    for d in sm["sensors"].values():
        assert all(s > 0 for s in d["std"]) and all(m >= s for m, s in zip(d["max_abs"], d["std"]))
    assert sm["flutter"]["reports"] == 20
    # every anemometer row arrives, including the last blocks published just before the anemometer exits
    for d in sm["anemometers"].values():
        assert d["missing_samples"] == 0 and d["mean_speed_mps"] > 0
    assert "nan" not in r.stdout.lower()
    for f in ("timeseries.png", "spectra.png", "record.npz"):
        assert (out / f).stat().st_size > 1000
    assert (out / "logs" / "structure.log").exists()


@pytest.mark.timeout(120)
def test_run_in_process_matches_the_summary_layout(tmp_path, capsys):
    """(``skewwind run`` in this test's process too: the summary is the test, not the process.)"""
    out = tmp_path / "c"
    r = cli_in_process(["run", "--in-process", "--duration", "10", "--spinup", "0", "--out", out, "--seed",
                        "3"], capsys)
    assert r.returncode == 0, r.stderr[-3000:]
    sm = json.loads((out / "summary.json").read_text())
    assert sm["mode"] == "in-process" and sm["duration_s"] == pytest.approx(10.0)


def test_run_rejects_bad_options(tmp_path):
    r = _run(["--in-process", "--duration", "-5", "--out", str(tmp_path)], dict(os.environ), 60)
    assert r.returncode == 2 and "duration_s = -5.0" in r.stderr and "Traceback" not in r.stderr
    assert "deprecated" not in r.stderr


@pytest.mark.timeout(120)
def test_run_composed_is_a_deprecated_alias_of_in_process(tmp_path, capsys):
    """(in this test's process: the notice and the mode are the test, not the process)"""
    out = tmp_path / "c"
    r = cli_in_process(["run", "--composed", "--duration", "2", "--spinup", "0", "--out", out], capsys)
    assert r.returncode == 0, r.stderr[-3000:]
    notice = [ln for ln in r.stderr.splitlines() if "deprecated" in ln]
    assert notice == ["skewwind run: --composed is deprecated, use --in-process"]
    assert json.loads((out / "summary.json").read_text())["mode"] == "in-process"


def test_progress_line_draws_the_final_state_once():
    import io

    from skewwind_ros.cli.run import Progress
    from skewwind_ros.twin import load_twin_config

    cfg = load_twin_config().replace(duration=10.0, spinup=0.0)
    buf = io.StringIO()
    p = Progress(cfg, cfg.n_steps, stream=buf)
    p(cfg.n_steps // 2, force=True)
    p(cfg.n_steps)
    p(cfg.n_steps, force=True)      # the run's closing call: nothing new to draw
    lines = buf.getvalue().splitlines()
    assert len(lines) == 2 and lines[-1].startswith("[" + "#" * 30 + "]")
