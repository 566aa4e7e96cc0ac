"""The FD benchmark's S_aa factory (bench/structure.py): its separation classes equal the direct formula."""

from __future__ import annotations

import numpy as np

from skewwind_ros.bench.structure import U_MEAN, _saa_factory
from skewwind_ros.structure import load_bridge


def test_saa_factory_equals_the_direct_formula_on_the_default_bridge():
    br = load_bridge()
    S = _saa_factory(br)
    f = np.array([0.003, 0.05, 0.4])
    got = S(f).copy()
    d = np.linalg.norm(br.mid[:, None, :] - br.mid[None, :, :], axis=-1)
    sigma, Lx, C = (3.0, 2.4, 1.5), (150.0, 50.0, 15.0), (10.0, 6.5, 3.0)
    for c in range(3):
        Sa = sigma[c] ** 2 * 4 * Lx[c] / U_MEAN / (1 + 6 * f * Lx[c] / U_MEAN) ** (5 / 3)
        want = Sa[:, None, None] * np.exp(-(C[c] / U_MEAN) * f[:, None, None] * d[None])
        np.testing.assert_allclose(got[:, c], want, rtol=1e-6, atol=0)  # separations rounded to 1 um
    # the class values are the same numbers, one per distinct separation
    assert S.n_classes == br.n_el
    np.testing.assert_array_equal(S.class_values(f)[:, :, S.classes], got)
