"""The real recording, as a new user runs it: import -> replay -> validate (and oma) on
../shared/data/bergsoysund/ with no remaps; its NaN dropouts stay reported gaps."""

from __future__ import annotations

import json
from pathlib import Path
import re
import shlex
import subprocess
import sys

from cli_helpers import cli_in_process
import numpy as np
from proc_helpers import LineProc
import pytest

pytest.importorskip("rclpy")

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.contract import DESCRIPTION_TOPIC, NAMESPACE, ros_name, sensor_topic  # noqa: E402

BERG = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "bergsoysund"
BERG_NPZ = BERG / "NTNU142M-2014-11-16_11-02-45_low.npz"
CLI = [sys.executable, "-m", "skewwind_ros.cli.main"]


def _cli(*args, env=None, timeout=600, cwd=None):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=cwd)


README = Path(__file__).resolve().parents[2] / "README.md"
DEMO_MARK = "<!-- tested: test/identification/test_bergsoysund.py"


def readme_demo() -> list[list[str]]:
    """The skewwind commands of the README's Bergsoysund demo block (the bash block after DEMO_MARK), as
    argument lists, the recording's folder resolved to where it is."""
    lines = README.read_text().splitlines()
    start = next(k for k, ln in enumerate(lines) if ln.startswith(DEMO_MARK))
    assert lines[start + 1].startswith("```bash"), lines[start + 1]
    end = next(k for k in range(start + 2, len(lines)) if lines[k].startswith("```"))
    text = "\n".join(lines[start + 2:end]).replace("\\\n", " ")
    cmds = []
    for ln in text.splitlines():
        tok = shlex.split(ln, comments=True)
        if not tok:
            continue
        assert tok[:3] == ["./dev", "sh", "skewwind"], ln
        cmds.append([t.replace("../shared/data/bergsoysund", str(BERG)) for t in tok[3:]])
    return cmds


def _recorder(env, out, regex) -> LineProc:
    """The recorder node as a process (wait for its "recording to" line, then finish it)."""
    return LineProc([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                     f"output:={out}", "-p", f"regex:={regex}", "-p", "discovery_period_s:=0.05"], env)


@pytest.mark.skipif(not BERG_NPZ.exists(), reason=f"the Bergsoysund recording is not at {BERG} (it is beside "
                    "the checkout in CI)")
@pytest.mark.ros
@pytest.mark.timeout(1200)
def test_import_replay_validate_oma_with_no_remaps(ros_env, tmp_path, capsys, monkeypatch):
    """import, validate, oma and calibrate run in this process (the commands' ``main``: what they compute
    is the test, not their process); replay and the recorder are processes on the test's ROS domain."""
    side = json.loads(BERG_NPZ.with_suffix(".json").read_text())
    n = side["n_samples"]
    sensors = sorted({c["sensor"] for c in side["channels"]})
    dead = {c["sensor"] for c in side["channels"] if c["n_nan"] == n}
    assert any(s[0].isdigit() for s in sensors)  # the case of the issue: names no ROS token may have
    bag = tmp_path / "berg"
    imp = cli_in_process(["import", BERG_NPZ, "-o", bag, "--utc-offset-hours", "1", "--json"], capsys)
    assert imp.returncode == 0, imp.stderr
    rep = json.loads(imp.stdout)
    live = [s for s in sensors if s not in dead]
    assert set(rep["topics"]) - {DESCRIPTION_TOPIC} == {
        sensor_topic("accelerometer", ros_name(s)) for s in live}
    assert set(rep["gaps"]) == dead and all(rep["gaps"][s]["samples_missing"] == n for s in dead)

    # replay every topic, as it is (no --remap), into the recorder; it records every one of them (the bridge
    # description too), so replay's --wait-subscribers finds a subscriber on each and starts at once
    got = tmp_path / "replayed"
    rec = _recorder(ros_env, got, f"^{NAMESPACE}accelerometer/|^{re.escape(DESCRIPTION_TOPIC)}$")
    try:
        rec.wait_line("recording to")
        rp = _cli("replay", bag, "--mode", "fast", "--wait-subscribers", "120", "--no-clock", env=ros_env)
        assert rp.returncode == 0, rp.stdout + rp.stderr
        assert "Invalid" not in rp.stderr and re.search(r"published \d+ messages", rp.stdout), rp.stdout
        assert "without subscribers" not in rp.stderr, rp.stderr
    finally:
        log = rec.finish(timeout=120)
    r = BagReader(got)
    assert r.report.intact, log
    assert r.topics[DESCRIPTION_TOPIC].count == 1, log
    for s in live:
        t = sensor_topic("accelerometer", ros_name(s))
        assert r.topics[t].count == n, (t, r.topics[t].count)
        m = r.decode(next(r.messages([t])))
        assert m.header.frame_id == s  # the original name is kept
    z = np.load(BERG_NPZ)
    t2s = sensor_topic("accelerometer", ros_name("2S"))
    got_z = [r.decode(m).linear_acceleration.z for m in r.messages([t2s])]
    np.testing.assert_array_equal(got_z, z["acc_2S_z"])

    # validate the replayed recording: FDD frequencies of the pontoons
    val = cli_in_process(["validate", got, "-o", tmp_path / "val", "--n-id", "4", "--fmax-id", "2.0",
                          "--json"], capsys)
    assert val.returncode == 0, val.stderr
    summ = json.loads(val.stdout)
    assert len(summ["identified_hz"]) == 4 and all(0 < f <= 2.0 for f in summ["identified_hz"])

    # the README's demo (its import is the one above): oma, calibrate, validate the calibrated twin
    demo = readme_demo()
    assert [c[0] for c in demo] == ["import", "oma", "calibrate", "validate"]
    done = {}
    monkeypatch.chdir(tmp_path)  # the demo's relative output folders
    for cmd in demo[1:]:
        done[cmd[0]] = r = cli_in_process(cmd, capsys)
        assert r.returncode == 0, f"skewwind {shlex.join(cmd)}:\n{r.stdout}\n{r.stderr}"

    # oma of the imported bag: the dead sensors are named, never a mode from them
    oma_dir = tmp_path / demo[1][demo[1].index("-o") + 1]
    res = json.loads((oma_dir / "modes.json").read_text())
    assert (oma_dir / "stabilisation.png").stat().st_size > 10_000
    assert all(any(d.startswith(f"{s}/") and "dead channel" in d for d in res["diagnostics"]) for s in dead)
    assert not any(c.split("/")[0] in dead for c in res["channels"])
    modes = res["modes"]
    assert len(modes) >= 3 and all(0.05 < m["f_hz"] < 2.0 and 0 < m["zeta"] < 0.1 for m in modes)
    assert sum(m["f_std_hz"] is not None for m in modes) >= 3

    # calibrate: fewer errors after; validate scores the approximate model and its calibrated files against
    # the recording's modes, and plots only the last one's paired modes in the band
    cal = json.loads(next((tmp_path / "berg_cal").glob("*_report.json")).read_text())
    assert cal["after"]["rms_freq_error"] < cal["before"]["rms_freq_error"]
    val_dir = tmp_path / demo[3][demo[3].index("-o") + 1]
    rep = json.loads((val_dir / "report.json").read_text())
    scores = rep["model_scores"]
    assert [s["bridge"] for s in scores] == [demo[3][k + 1] for k, t in enumerate(demo[3]) if t == "--bridge"]
    assert len(scores) >= 2 and all(len(s["modes"]) == len(modes) for s in scores)
    before, after = scores[0], scores[-1]
    assert before["rms_freq_error"] == pytest.approx(cal["before"]["rms_freq_error"], rel=1e-6)
    assert after["n_pairs"] >= before["n_pairs"] - 1 and after["rms_freq_error"] < before["rms_freq_error"]
    f_top = float(demo[3][demo[3].index("--fmax-id") + 1])
    assert rep["model_frequencies"] == [f for f in after["paired_model_hz"] if f <= f_top]
    assert 0 < len(rep["model_frequencies"]) <= len(modes)
    assert (val_dir / "identification.png").stat().st_size > 10_000
    out = done["validate"].stdout
    assert f"RMS frequency error {100 * after['rms_freq_error']:.1f} %" in out, out
    assert "bridge 1/" in done["validate"].stderr and "writing" in done["validate"].stderr
