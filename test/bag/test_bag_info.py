"""``skewwind info BAG``: rosbag2's ``ros2 bag info`` layout with rates, offered QoS, provenance and the loss
account, on a bag the writer makes, a damaged one and ones that are no bag."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from bag_fixtures import TOPICS  # noqa: E402

from skewwind_ros.bag.info import bag_info, format_size  # noqa: E402
from skewwind_ros.contract import CLOCK_TOPIC, DESCRIPTION_TOPIC, sensor_topic  # noqa: E402


def _info(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", "info", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def _fields(text: str) -> dict[str, str]:
    """``Label:`` -> the value on its line (rosbag2's layout: values from column 20)."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^([A-Z][A-Za-z ]+:) +(.*)$", line)
        if m:
            assert len(m.group(1)) < 19 and line[19] != " ", f"value not in column 20: {line!r}"
            out[m.group(1)] = m.group(2)
    return out


def test_info_of_a_written_bag(small_bag):
    path, written = small_bag
    res = _info(path, "--verbose")
    assert res.returncode == 0, res.stderr
    f = _fields(res.stdout)
    assert f["Files:"] == "small_0.mcap" and f["Storage id:"] == "mcap" and f["ROS Distro:"] == "kilted"
    assert f["Messages:"] == str(len(written))
    t = [w[2] for w in written]
    span = max(t) - min(t)
    assert f["Duration:"] == f"{span // 10**9}.{span % 10**9:09d}s"
    assert f["Start:"].endswith(f"({min(t) // 10**9}.{min(t) % 10**9:09d})")
    assert f["Compression:"].startswith("zstd (") and "chunks)" in f["Compression:"]
    size = sum(p.stat().st_size for p in path.glob("*.mcap"))
    assert f["Bag size:"] == format_size(size)
    lines = {m.group(1): m.group(0) for m in re.finditer(r"Topic: (\S+) \| Type: .*", res.stdout)}
    assert set(lines) == set(TOPICS)
    counts = {top: sum(1 for w in written if w[0] == top) for top in TOPICS}
    for top, typ in TOPICS.items():
        assert f"Type: {typ} | Count: {counts[top]} | Serialization Format: cdr" in lines[top]
    # 20 Hz steps (make_messages): the anemometer at 20 Hz, GNSS every 4th step: 5 Hz
    assert "| Rate: 20 Hz" in lines[sensor_topic("anemometer", "a1")]
    assert "| Rate: 5 Hz" in lines[sensor_topic("gnss", "g1")]
    assert "| Rate: -" in lines[DESCRIPTION_TOPIC]  # one message: no rate
    assert res.stdout.count("offered QoS: reliability reliable") == len(TOPICS)
    block = res.stdout.split("Provenance:", 1)[1].split("\nLoss:", 1)[0].splitlines()
    prov = [block[0].strip()] + [ln[19:] for ln in block[1:]]
    assert {"seed: 7", "bridge_id: test", "package: skewwind_ros"} <= set(prov)  # the writer's provenance
    assert f["Loss:"].startswith("lost: 0 messages (exact")
    assert _info(path, "-t").stdout.split() == list(TOPICS)


def test_info_of_a_damaged_bag_prints_the_loss(small_bag, tmp_path):
    path, written = small_bag
    f = next(path.glob("*.mcap"))
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])  # cut like kill -9 / a full disk
    res = _info(path)
    assert res.returncode == 0, res.stderr
    info = bag_info(path)
    assert 0 < info.messages < len(written) and not info.report.intact
    loss = res.stdout.split("Loss:", 1)[1]
    assert "DAMAGED" in loss and "lost:" in loss
    assert f"Messages:          {info.messages}" in res.stdout


@pytest.mark.parametrize("what", ["garbage", "empty_folder"])
def test_info_of_no_bag_is_one_line_and_exit_2(tmp_path, what):
    if what == "garbage":
        bag = tmp_path / "corrupt.mcap"
        bag.write_bytes(b"this is not an mcap file\n" * 40)
    else:
        bag = tmp_path / "empty"
        bag.mkdir()
    res = _info(bag)
    assert res.returncode == 2
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("skewwind info: error:") and str(bag.name) in err[0]
    assert CLOCK_TOPIC not in res.stdout
