"""EFDD against closed forms: the exact spectral matrix of a 2-DOF system, simulated records with known poles,
the Welch window's bias, and no estimate where there is no mode."""

from __future__ import annotations

import numpy as np
from oma_sim import chain_modes, simulate
import pytest
from scipy.signal.windows import hann

from skewwind_ros.identification.efdd import efdd, efdd_from_spectra
from skewwind_ros.identification.fdd import csd_matrix

F0 = np.array([1.0, 2.7])
Z0 = np.array([0.02, 0.01])
PHI = np.array([[1.0, 0.6, -0.4], [0.5, -1.0, 0.8]]).T  # (3 channels, 2 modes)


def _exact_spectra(kind: str, fs: float = 20.0, nf: int = 8193) -> tuple[np.ndarray, np.ndarray]:
    """Closed form: G(f) = Phi |H(f)|^2 Phi^T of uncorrelated white modal forces (unit PSD), H the SDOF
    receptance (displacement) or accelerance (acceleration) of each mode."""
    f = np.linspace(0, fs / 2, nf)
    w, wj = 2 * np.pi * f[:, None], 2 * np.pi * F0
    H = 1 / (wj ** 2 - w ** 2 + 2j * Z0 * wj * w)
    if kind == "acceleration":
        H = -w ** 2 * H
    return f, np.einsum("ij,fj,kj->fik", PHI, np.abs(H) ** 2, PHI)


@pytest.mark.parametrize("kind", ["displacement", "acceleration"])
def test_exact_two_dof_spectra_give_the_poles(kind):
    f, G = _exact_spectra(kind)
    modes = efdd_from_spectra(f, G, [1.01, 2.69])
    for m, f0, z0, j in zip(modes, F0, Z0, range(2)):
        assert m.note == "" and m.n_extrema == 20
        assert m.f_hz == pytest.approx(f0, rel=1e-4)
        assert m.zeta == pytest.approx(z0, rel=0.01)
        p = PHI[:, j]
        assert abs(np.vdot(p, m.phi)) ** 2 / (p @ p * np.vdot(m.phi, m.phi).real) > 0.999


def test_welch_window_bias_is_divided_out():
    """Short Welch windows widen the bell (the correlation is multiplied by the window's autocorrelation):
    without the correction the damping comes out too high, with it close to the truth."""
    fc, ph = chain_modes()
    zeta = np.array([0.02, 0.015, 0.01])
    y, ft, zt = simulate(fc, zeta, ph, 40.0, 600.0, 3)
    nper = 128  # 3.2 s: zeta w T_win = 1.8 for the first mode (measured: 3.0 x the truth uncorrected)
    sd = y.std(axis=0)
    f, G, _nw = csd_matrix(y / sd, 40.0, nper)
    raw = efdd_from_spectra(f, G, ft[:1], skip=1)
    fixed = efdd_from_spectra(f, G, ft[:1], skip=1, window=hann(nper, sym=False))
    assert raw[0].zeta > 2 * zt[0]
    assert abs(fixed[0].zeta / zt[0] - 1) < 0.2


@pytest.mark.parametrize("seed", range(6))
def test_simulated_records_within_the_tolerances(seed):
    fc, ph = chain_modes()
    zeta = np.array([0.02, 0.015, 0.01])
    y, ft, zt = simulate(fc, zeta, ph, 40.0, 300.0, seed)
    modes = efdd(y, 40.0, ft * 1.003, nperseg=1024)
    for m, f0, z0 in zip(modes, ft, zt):
        assert abs(m.f_hz / f0 - 1) < 0.005
        assert abs(m.zeta / z0 - 1) < 0.35


def test_no_estimate_without_a_decaying_correlation():
    """White noise has no mode: a bell of a few bins gives too few extrema and says so (NaN, a note)."""
    rng = np.random.default_rng(2)
    modes = efdd(rng.standard_normal((12000, 3)), 40.0, [3.0, 7.0], nperseg=1024)
    assert all(np.isnan(m.f_hz) and np.isnan(m.zeta) and m.note for m in modes), modes
    with pytest.raises(ValueError, match="gap-free"):
        efdd(np.full((3000, 2), np.nan), 40.0, [1.0], nperseg=1024)
