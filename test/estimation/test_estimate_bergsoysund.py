"""``skewwind estimate`` on the real recording (../shared/data/bergsoysund: no wind, wave-driven, two dead
sensors): the machinery runs, names the dead sensors and refuses the undetectable random-walk variant.
The numbers' quality is reported in docs/estimation.md, not asserted."""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

from cli_helpers import cli_in_process
import pytest

BERG_NPZ = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "bergsoysund" / \
    "NTNU142M-2014-11-16_11-02-45_low.npz"
CLI = [sys.executable, "-m", "skewwind_ros.cli.main"]


@pytest.mark.skipif(not BERG_NPZ.exists(), reason="the Bergsoysund recording is not beside the checkout")
@pytest.mark.timeout(900)
def test_leave_one_out_on_the_bergsoysund_recording(tmp_path, capsys):
    """import and the two estimates in this process (what they compute is the test); the refusal's exit 2
    from a real process."""
    pytest.importorskip("rclpy")
    bag = tmp_path / "berg"
    imp = cli_in_process(["import", BERG_NPZ, "-o", bag, "--utc-offset-hours", "1"], capsys)
    assert imp.returncode == 0, imp.stderr
    for variant in (["--variant", "buffeting"], ["--variant", "unknown-input", "--tau-s", "100"]):
        out = tmp_path / variant[1]
        r = cli_in_process(["estimate", bag, "--bridge", "bergsoysund", "--n-modes", "20", "--hold-out",
                            "s3N", "--no-plots", "-o", out, *variant], capsys)
        assert r.returncode == 0, r.stderr
        summ = json.loads((out / "estimate.json").read_text())
        assert summ["load_rule"] == "flat" and summ["load_scale"] > 0  # no wind: the level is fitted
        assert all(any(n.startswith(f"{d}:") and "dead" in n for n in summ["notes"]) for d in ("s6S", "s6N"))
        h = summ["hold_out"][0]
        assert h["sensor"] == "s3N" and [c["channel"] for c in h["channels"]] == ["s3N/x", "s3N/y", "s3N/z"]
        assert all(c["nrmse"] is not None and 0 <= c["coverage_2sigma"] <= 1 for c in h["channels"])
    # the pure random walk with accelerometers only is not detectable: one line, exit 2
    r = subprocess.run([*CLI, "estimate", str(bag), "--bridge", "bergsoysund", "--n-modes", "20",
                        "--hold-out", "s3N", "--no-plots", "-o", str(tmp_path / "rw"), "--variant",
                        "unknown-input"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "not detectable" in r.stderr and "Traceback" not in r.stderr
