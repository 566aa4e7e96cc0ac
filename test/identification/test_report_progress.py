"""The validation report's PSD plots: one reused figure, a progress call per plot, and the CLI's throttled
"PSD plot k/N" lines."""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.identification import validate_arrays, write_report


@pytest.fixture(scope="module")
def report():
    rng = np.random.default_rng(7)
    fs, n = 5.0, 4096
    t = np.arange(n) / fs
    names = [f"S{i}/{a}" for i in range(1, 4) for a in "yz"]
    measured = {k: np.cumsum(rng.normal(size=n)) * 1e-3 + rng.normal(size=n) * 1e-3 for k in names}
    predicted = {k: 0.9 * v + 1e-4 * rng.normal(size=n) for k, v in measured.items()}
    predicted["S3/z"][:] = 0.0  # a flat prediction: a PSD of zeros must still plot (log axes mask it)
    return validate_arrays(t, measured, predicted, n_id=2)


def test_progress_called_once_per_plot_and_every_file_written(report, tmp_path):
    calls = []
    paths = write_report(report, tmp_path, progress=lambda k, n: calls.append((k, n)))
    n = sum(1 for ch in report["channels"].values() if ch.get("f"))
    assert n == 6
    assert calls == [(k, n) for k in range(1, n + 1)]
    page = paths["html"].read_text()
    for name in report["channels"]:
        png = tmp_path / f"psd_{name.replace('/', '_')}.png"
        assert png.stat().st_size > 5000 and png.name in page
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # each plot has its own channel's data, not the previous one's (one figure, lines updated)
    assert (tmp_path / "psd_S1_y.png").read_bytes() != (tmp_path / "psd_S2_y.png").read_bytes()


def test_progress_counts_only_the_plots_drawn(report, tmp_path):
    calls = []
    write_report(report, tmp_path, max_plots=2, progress=lambda k, n: calls.append((k, n)))
    assert calls == [(1, 2), (2, 2)]
    assert len(list(tmp_path.glob("psd_*.png"))) == 2
    calls.clear()
    write_report(report, tmp_path / "none", max_plots=0, progress=lambda k, n: calls.append((k, n)))
    assert calls == [] and (tmp_path / "none" / "index.html").exists()


def test_validate_prints_a_psd_line_every_tenth(capsys):
    from skewwind_ros.cli.validate import _Progress

    cb = _Progress().tenths("PSD plot")
    for k in range(1, 40):
        cb(k, 39)
    lines = [ln for ln in capsys.readouterr().err.replace("\r", "\n").splitlines() if "PSD plot" in ln]
    assert len(lines) == 11  # 1/39, then each further 10 %, the last 39/39
    assert lines[0].endswith("PSD plot 1/39") and lines[-1].endswith("PSD plot 39/39")


def test_a_channel_with_nothing_positive_still_plots(report, tmp_path):
    """All-zero spectra (a dead channel after a live one): a plot of its own, not the last one's limits."""
    import copy

    rep = copy.deepcopy(report)
    dead = rep["channels"]["S2/y"]
    dead["psd_measured"] = [0.0] * len(dead["f"])
    dead["psd_predicted"] = [0.0] * len(dead["f"])
    calls = []
    write_report(rep, tmp_path, progress=lambda k, n: calls.append(k))
    assert calls == list(range(1, 7))
    assert (tmp_path / "psd_S2_y.png").stat().st_size > 5000
