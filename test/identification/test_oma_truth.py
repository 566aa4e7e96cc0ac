"""OMA against the in-wind truth: records the twin's own physics makes, with known aeroelastic eigenvalues.

The records (``oma_twin.py``): the 3-DOF section model ``section_3dof`` (sway, heave, pitch) in a 20 m/s mean
wind at 30 deg yaw, its response from the structure package's exact modal integrator with the linearised
self-excited forces (eqs. 132-135) under the buffeting loads (eq. 49) of turbulence from the wind package;
three accelerations (sway, heave at both deck edges), 5 % sensor noise, 1 Hz, **10 h per record** (36 000
samples). The truth is the flutter package's in-wind eigenvalue of each mode at that mean wind (not the dry
one): f = 0.0520, 0.1000, 0.2751 Hz, zeta = 0.95 %, 3.94 %, 0.48 % (dry 0.052, 0.100, 0.278 Hz, all 0.5 %), so
zeta w T = 112, 890, 297 (>= 20 for every mode). The band asked for is 0.02 .. 0.45 Hz: all three modes are in
it and all three are scored.

Over 20 seeds (60 modes): every mode found and no other, f within 0.5 %, zeta within 25 % of the truth, and
the 95 % intervals ``x +- t(0.975, K-1) u`` of the jackknife uncertainty cover the truth a number of times
inside the two-sided binomial band (0.5 % .. 99.5 % quantiles of Binomial(60, 0.95); measured: 58 and 58 of
60 for f and zeta, the RMS of error / u per mode 0.7 .. 1.5, as a t(4) variable's 1.41).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from oma_twin import FS_HZ, T_S, record, truth
import pytest
from scipy.stats import binom
from scipy.stats import t as tdist

from skewwind_ros.identification.oma import identify_modes

SEEDS = range(20)
BAND = (0.02, 0.45)
NAMES = ["deck/y", "left/z", "right/z"]


@lru_cache(maxsize=1)
def _results():
    return [identify_modes(record(s), FS_HZ, names=NAMES, max_order=30, f_range=BAND, segments=5)
            for s in SEEDS]


def test_the_truth_is_the_in_wind_eigenvalue():
    """The in-wind modes differ from the dry ones by more than the tolerances: a dry truth would fail."""
    tr = truth()
    assert np.all((tr.f_hz > BAND[0]) & (tr.f_hz < BAND[1])) and len(tr.f_hz) == 3
    assert abs(tr.f_hz[2] / tr.f_dry_hz[2] - 1) > 0.005  # pitch: aerodynamic stiffness lowers it by 1 %
    assert tr.zeta[1] > 5 * tr.zeta_dry[1]  # heave: aerodynamic damping (3.9 % in wind, 0.5 % dry)
    assert np.all(tr.zeta * 2 * np.pi * tr.f_hz * T_S >= 20)


@pytest.mark.timeout(300)
def test_every_mode_in_the_band_within_the_tolerances():
    tr = truth()
    for seed, res in zip(SEEDS, _results()):
        assert len(res.modes) == 3, (seed, [(m.f_hz, m.zeta) for m in res.modes])
        for m, f, z in zip(res.modes, tr.f_hz, tr.zeta):
            assert abs(m.f_hz / f - 1) <= 0.005, (seed, m.f_hz, f)
            assert abs(m.zeta / z - 1) <= 0.25, (seed, m.zeta, z)


@pytest.mark.timeout(300)
def test_stated_uncertainty_covers_the_truth_as_often_as_it_claims():
    tr = truth()
    n = hit_f = hit_z = 0
    for res in _results():
        for m, f, z in zip(res.modes, tr.f_hz, tr.zeta):
            assert m.n_segments >= 3 and m.f_std_hz > 0 and m.zeta_std > 0
            k = tdist.ppf(0.975, m.n_segments - 1)
            n += 1
            hit_f += abs(m.f_hz - f) <= k * m.f_std_hz
            hit_z += abs(m.zeta - z) <= k * m.zeta_std
    lo, hi = binom.ppf(0.005, n, 0.95), binom.ppf(0.995, n, 0.95)
    assert n == 60 and lo <= hit_f <= hi and lo <= hit_z <= hi, (n, hit_f, hit_z, lo, hi)
