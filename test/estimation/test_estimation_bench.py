"""The estimation benchmark runs and reports every figure (no wall-clock assertion)."""

from __future__ import annotations

import re

import pytest

from skewwind_ros.bench import estimation


@pytest.mark.timeout(600)
def test_bench_runs_and_reports(capsys):
    assert estimation.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "20 modes (60 states), 39 channels at 20 Hz" in out, out
    for pat in (r"filter \(batch\): [\d.]+ s = [\d.]+ us/step = \d+x real time",
                r"smoother \(filter \+ RTS pass\): [\d.]+ s", r"peak RSS [\d.]+ GB",
                r"steady state is \d+x faster \(batch\)"):
        assert re.search(pat, out), (pat, out)
