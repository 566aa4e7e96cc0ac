"""The data behind the plots of `skewwind run` and `skewwind modes` (not their pixels): the readable window
and the whole-record envelope, stacked sensors that do not hide each other, the modal truncation frequency,
and mode shapes of every kind."""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.cli._run_plots import PLOT_WINDOW_S, stack_offsets, truncation_hz, window_and_envelope
from skewwind_ros.cli.modes import KINDS, mode_kinds, modes_to_plot, pontoon_strain_share
from skewwind_ros.structure import DEFAULT_BRIDGE, load_bridge, modal_model
from skewwind_ros.twin import load_twin_config
from skewwind_ros.twin.structure_stage import modal_model_of


def test_window_is_the_newest_120_s_and_the_envelope_holds_every_sample():
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 1200.0, 0.05)  # a 1200 s record at 20 Hz
    x = rng.normal(size=(t.size, 3)) * [1.0, 2.0, 0.5]
    x[5000, 1] = 40.0  # a spike: the envelope of the whole record must show it
    x[7000, 2] = np.nan  # a row never received
    ev = window_and_envelope(t, x, n_bins=600)
    assert ev["t_window"][0] == pytest.approx(t[-1] - PLOT_WINDOW_S) and ev["t_window"][-1] == t[-1]
    assert np.array_equal(ev["x_window"], x[t >= t[-1] - PLOT_WINDOW_S], equal_nan=True)
    edges = ev["t_bins"]
    assert edges[0] == t[0] and edges[-1] == t[-1] and ev["lo"].shape == (600, 3)
    for b in (0, 250, 599):  # independent truth: numpy over the samples of each bin
        m = (t >= edges[b]) & ((t < edges[b + 1]) if b < 599 else (t <= edges[b + 1]))
        assert ev["lo"][b] == pytest.approx(np.nanmin(x[m], axis=0))
        assert ev["hi"][b] == pytest.approx(np.nanmax(x[m], axis=0))
    assert np.nanmax(ev["hi"][:, 1]) == 40.0
    assert np.nanmin(ev["lo"], axis=0) == pytest.approx(np.nanmin(x, axis=0))


def test_stacked_sensors_do_not_overlap():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(5000, 4)) * [0.01, 0.03, 0.02, 0.01] + [0.0, 1.0, -2.0, 0.5]  # 4 sensors
    m, off = stack_offsets(x)
    assert m == pytest.approx(x.mean(axis=0))
    drawn = x - m + off
    for c in range(3):  # every band lies wholly above the one below it
        assert drawn[:, c + 1].min() > drawn[:, c].max()


def test_truncation_frequency_is_the_highest_retained_mode():
    cfg = load_twin_config()
    f = truncation_hz(cfg)
    freqs = modal_model_of(cfg.bridge, cfg.n_modes).freqs_hz
    assert f == freqs.max() == freqs[cfg.n_modes - 1]
    assert 0.5 < f < 1.5  # the default bridge's 100th mode: the drop seen near 0.9 Hz in spectra.png


def test_modes_plot_shows_every_kind_lowest_first():
    mm = modal_model_of(DEFAULT_BRIDGE, 100)
    kinds = mode_kinds(mm)
    sel = modes_to_plot(kinds, per_kind=2, n_max=8)
    assert sorted({kinds[j] for j in sel}) == sorted(KINDS)  # the old plot: modes 1..8, all lateral
    for k in KINDS:
        lowest = list(np.flatnonzero(kinds == k)[:2])
        assert sorted(j for j in sel if kinds[j] == k) == lowest
    # a small budget still shows each kind once
    assert sorted({kinds[j] for j in modes_to_plot(kinds, 2, 4)}) == sorted(KINDS)
    # pontoon modes: vertical by kinetic energy, most strain energy in the pontoons' hydrostatic springs
    share = pontoon_strain_share(mm)
    pont = kinds == "pontoon"
    assert pont.any() and (np.asarray(mm.classes)[pont] == "vertical").all() and (share[pont] > 0.5).all()
    assert (share <= 1.0 + 1e-6).all()  # mass-normalised: the whole strain energy is omega^2 / 2


def test_bridge_without_pontoons_has_no_pontoon_modes():
    mm = modal_model(load_bridge("section_3dof"), None)
    assert not (pontoon_strain_share(mm)).any()
    assert "pontoon" not in set(mode_kinds(mm))
