"""Fixtures of the dashboard tests: child processes that are always killed, free ports, chromium."""

from __future__ import annotations

import json
import os
from pathlib import Path
import queue
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts"
CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proc:
    """A child process whose output lines are collected by a thread (so pipes never fill)."""

    def __init__(self, args: list[str], env: dict[str, str]):
        self.args = args
        self.p = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  bufsize=1, start_new_session=True)
        self.lines: list[str] = []
        self._q: queue.Queue[str] = queue.Queue()
        self._t = threading.Thread(target=self._pump, daemon=True)
        self._t.start()

    def _pump(self) -> None:
        for line in self.p.stdout:
            self.lines.append(line.rstrip("\n"))
            self._q.put(line)

    def wait_line(self, needle: str, timeout: float = 60.0) -> str:
        end = time.monotonic() + timeout
        for line in list(self.lines):
            if needle in line:
                return line
        while time.monotonic() < end:
            try:
                line = self._q.get(timeout=0.1)
            except queue.Empty:
                if self.p.poll() is not None and self._q.empty():
                    break
                continue
            if needle in line:
                return line
        raise AssertionError(f"{self.args[:3]} did not print {needle!r}; output:\n" + "\n".join(self.lines))

    def terminate(self) -> None:
        if self.p.poll() is None:
            self.p.terminate()

    def kill(self) -> None:
        """SIGTERM (unless ``terminate`` sent it already), 5 s to exit, then SIGKILL."""
        self.terminate()
        try:
            self.p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait(timeout=5)


@pytest.fixture
def procs(ros_env):
    """``start(args) -> Proc`` with the test's ROS environment; every process is killed at teardown."""
    started: list[Proc] = []

    def start(args: list[str]) -> Proc:
        p = Proc(args, ros_env)
        started.append(p)
        return p

    yield start
    for p in reversed(started):  # SIGTERM to all first: they shut down together, not one after another
        p.terminate()
    for p in reversed(started):
        p.kill()


def publisher_args(spec: dict) -> list[str]:
    return [sys.executable, "-m", "skewwind_ros.dashboard.contract_publisher", "--spec", json.dumps(spec)]


def node_args(name: str, *args: str) -> list[str]:
    return [sys.executable, "-c", f"import sys; from skewwind_ros.nodes.{name} import main; sys.exit(main())",
            *args]


def get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as r:
        return json.loads(r.read())


def poll_json(url: str, pred, timeout: float = 60.0) -> dict:
    end = time.monotonic() + timeout
    last = None
    while time.monotonic() < end:
        try:
            last = get_json(url)
            if pred(last):
                return last
        except (OSError, KeyError, TypeError):
            pass
        time.sleep(0.1)
    raise AssertionError(f"condition not met at {url} within {timeout} s; "
                         f"last state: {json.dumps(last)[:3000]}")


@pytest.fixture
def browser(tmp_path):
    """A headless Debian chromium driven by selenium (skips with the reason when either is missing)."""
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        pytest.skip(f"headless browser tests need Debian's chromium and chromium-driver ({CHROMIUM}, "
                    f"{CHROMEDRIVER}); './dev test' installs them from requirements/apt.txt")
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium (requirements/test.txt) missing")
    from selenium.webdriver.chrome.service import Service

    os.environ["SE_OFFLINE"] = "true"  # Selenium Manager must never try to download a browser or driver

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
              "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
              f"--user-data-dir={tmp_path / 'chromium-profile'}", "--window-size=1280,1700"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(executable_path=shutil.which(CHROMEDRIVER) or CHROMEDRIVER),
                           options=opts)
    try:
        yield drv
    finally:
        drv.quit()
