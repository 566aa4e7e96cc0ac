"""The ROS-free twin: wiring of the cores checked against independent truths.

* linear buffeting loads = derivative of the non-linear loads w.r.t. the turbulence (frames Gw <-> Gs right);
* the self-excited part of the non-linear loads, linearised, is -K_AE Delta - C_AE Delta_dot: what the linear
  structure stage carries on its left-hand side (so linear aero_forces must not emit it again);
* determinism (same seed -> bit-identical), seed sensitivity, and the effect of the one-step lag of the
  non-linear node pipeline against the coupled in-process solution.
"""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.twin import LoadStage, Twin, build_layout, load_twin_config
from skewwind_ros.twin.load_stage import element_aero, element_mean_wind


@pytest.fixture(scope="module")
def cfg():
    return load_twin_config().replace(duration=20.0, spinup=0.0, n_modes=20, stream_hop_s=30.0)


@pytest.fixture(scope="module")
def layout(cfg):
    return build_layout(cfg)


def _table(cfg, layout, a):
    U, b, t = element_mean_wind(cfg, layout)
    W = np.zeros((1, layout.n_elements, 6))
    W[0, :, :3] = a
    W[0, :, 3], W[0, :, 4], W[0, :, 5] = U, b, t
    return W


def test_linear_buffeting_is_the_derivative_of_the_nonlinear_loads(cfg, layout):
    E = layout.n_elements
    lin = LoadStage(cfg, layout)
    nl = LoadStage(cfg.replace(aero_mode="nonlinear"), layout)
    rng = np.random.default_rng(1)
    a = rng.standard_normal((E, 3))
    h = 1e-4
    d = (nl.forces(_table(cfg, layout, h * a)) - nl.forces(_table(cfg, layout, -h * a)))[0] / (2 * h)
    f = lin.forces(_table(cfg, layout, a))[0]
    assert np.allclose(d, f, rtol=1e-5, atol=1e-6 * np.abs(f).max())


def test_selfexcited_linearisation_equals_structure_K_AE_C_AE(cfg, layout):
    E = layout.n_elements
    nl = LoadStage(cfg.replace(aero_mode="nonlinear"), layout)
    U, b, t = element_mean_wind(cfg, layout)
    ae = element_aero(layout, U, b, t)
    W = _table(cfg, layout, np.zeros((E, 3)))
    rng = np.random.default_rng(2)
    scale = np.r_[np.full(3, 1.0), np.full(3, 0.01), np.full(3, 1.0), np.full(3, 0.01)]
    x = rng.standard_normal((E, 12)) * scale
    h = 1e-4
    d = (nl.forces(W, h * x) - nl.forces(W, -h * x))[0] / (2 * h)
    expect = -np.einsum("eij,ej->ei", ae.K_AE, x[:, :6]) - np.einsum("eij,ej->ei", ae.C_AE, x[:, 6:])
    assert np.allclose(d, expect, rtol=1e-5, atol=1e-6 * np.abs(expect).max())


def test_linear_loads_carry_no_motion_term(cfg, layout):
    lin = LoadStage(cfg, layout)
    W = _table(cfg, layout, np.ones((layout.n_elements, 3)))
    assert np.array_equal(lin.forces(W, np.ones((layout.n_elements, 12))), lin.forces(W, None))


@pytest.mark.timeout(120)
def test_same_seed_bit_identical_other_seed_differs(cfg):
    r1 = Twin(cfg, with_flutter=False).run(200)
    r2 = Twin(cfg, with_flutter=False).run(200)
    r3 = Twin(cfg.replace(seed=cfg.seed + 1), with_flutter=False).run(200)
    assert np.array_equal(r1.sensors, r2.sensors) and np.array_equal(r1.anemometers, r2.anemometers)
    assert np.all(np.isfinite(r1.sensors))
    assert not np.allclose(r1.sensors, r3.sensors)


@pytest.mark.timeout(120)
def test_nonlinear_lag_against_coupled_solution(cfg):
    """Forces at step n from the motion of step n-1 (node pipeline) versus the motion of step n (coupled):
    with a 0.05 s step and the bridge's slow modes the lag changes the response by well under 1 %."""
    c = cfg.replace(aero_mode="nonlinear")
    n = 200
    lag = Twin(c, with_flutter=False).run(n).sensors
    cpl = Twin(c, with_flutter=False).run_coupled(n, iterations=3)
    acc = [j for j, s in enumerate(build_layout(c).sensors) if s.kind == "accelerometer"]
    rel = np.linalg.norm(lag[:, acc, :3] - cpl[:, acc, :3]) / np.linalg.norm(cpl[:, acc, :3])
    assert 0.0 < rel < 0.01


@pytest.mark.timeout(120)
def test_2d_normal_projection_close_to_3d_for_near_normal_wind(cfg):
    """The shipped 3D table is the cosine-rule extension of the same normal-wind curves, and the design
    storm blows nearly normal to the mid-span: the 2D+1D and 3D linear twins must then agree closely (the
    approaches differ only through the axial term and the skew of the curved ends)."""
    n = 400
    r2 = Twin(cfg.replace(aero_model="2d"), with_flutter=False).run(n).sensors[:, :, :3].std(0)
    r3 = Twin(cfg, with_flutter=False).run(n).sensors[:, :, :3].std(0)
    assert np.all(np.isfinite(r2))
    assert np.allclose(r2, r3, rtol=0.1)
    with pytest.raises(ValueError, match="3D approach only"):
        LoadStage(cfg.replace(aero_model="2d", aero_mode="nonlinear"), build_layout(cfg))


def test_prefetched_wind_equals_inline_stream(cfg, layout):
    from skewwind_ros.twin import WindStage

    a, b = WindStage(cfg, layout), WindStage(cfg, layout)
    b.start_prefetch(chunk=37, depth=2)
    try:
        x = [a.next_block(n) for n in (1, 5, 50, 3)]
        y = [b.next_block(n) for n in (1, 5, 50, 3)]
    finally:
        b.stop_prefetch()
    for (xa, xe), (ya, ye) in zip(x, y):
        assert np.array_equal(xa, ya) and np.array_equal(xe, ye)


class _Health:
    def __init__(self):
        self.log = []

    def fault(self, item, message, values=None, error=False):
        self.log.append((item, message))

    def ok(self, item, message="ok", values=None):
        self.log.append((item, message))

    def level(self, item):
        return ""


def test_conditional_field_from_measured_anemometers(cfg, layout):
    """Measured (here: simulated) anemometer samples -> conditional element field: emitted after one
    segment, contiguous stamps, finite, with the measured mean speed; a sensor going silent rebuilds it."""
    from skewwind_ros.twin import WindStage
    from skewwind_ros.twin.wind_stage import ConditionalField

    st = WindStage(cfg, layout)
    src = st  # its simulated anemometers stand in for the measured ones
    buf = st.measured_buffer([s.id for s in layout.anemometers], silent_steps=10)
    cond = ConditionalField(st, hop_s=2.0, long_hop_s=20.0)
    h = _Health()
    dt = cfg.dt_ns
    got = []
    for k in range(200):
        anem, _ = src.next_block(1)
        for j, sid in enumerate(buf.ids):
            if not (sid == "W3" and k >= 150):          # W3 goes silent at step 150
                buf.add(sid, k * dt, "enu", anem[0, j], h)
        r = cond.push(buf, k * dt, 1, dt, h)
        if r is not None:
            got.append(r)
    assert got, h.log
    t_first = [t for t, _ in got]
    assert t_first[0] == 0  # the first output is the field at the first measured sample
    assert all(np.all(np.isfinite(tab)) for _t, tab in got)
    U = np.mean([tab[:, :, 3].mean() for _t, tab in got])
    assert 25.0 < U < 35.0
    assert any("(re)started with 2 anemometers" in m for _i, m in h.log)
    assert t_first == sorted(t_first)  # stamps never go back, also across the rebuild


def test_flutter_stage_background_resolve_keeps_last_margin_until_done(cfg, layout):
    """Live mode re-solves the margin in a worker thread: statuses in between keep the last solve, the new
    one is used once done; the first solve is made in the call."""
    import threading

    from skewwind_ros.twin.flutter_stage import FlutterStage

    polar = (np.linspace(-np.pi, np.pi, 5), np.full(5, 80.0), np.full(5, 80.0), np.full(5, 0.3))
    st = FlutterStage(cfg, layout, polar=polar, background=True)
    gate, calls = threading.Event(), []

    class _FM:
        def __init__(self, U_cr):
            self.U_cr, self.margin, self.zeta_now, self.f_cr = U_cr, 2.0, 0.01, 0.3

    def solve(U, beta):
        calls.append((U, threading.current_thread().name))
        if len(calls) > 1:
            assert gate.wait(20.0)
        return U, beta, _FM(60.0 + len(calls))

    st._solve = solve
    W = _table(cfg, layout, np.zeros((layout.n_elements, 3)))
    per_s = st.per_s
    t = 0

    def feed(seconds, scale=1.0):
        nonlocal t
        out = []
        Wk = W.copy()
        Wk[..., 3] *= scale
        for _ in range(seconds * per_s):
            out += st.update(t * cfg.dt_ns, Wk, cfg.dt_ns)
            t += 1
        return out

    first = feed(1)
    assert first[-1][1]["U_cr_mps"] == 61.0 and calls[0][1] == threading.current_thread().name
    # the mean speed moves by >2 % (window mean of a 30 % jump) and 10 s have passed: background re-solve
    during = feed(12, scale=1.3)
    assert len(calls) == 2 and calls[1][1].startswith("flutter-solve")
    assert all(s["U_cr_mps"] == 61.0 for _, s in during)   # still the last solve while it runs
    gate.set()
    for _ in range(200):
        after = feed(1, scale=1.3)
        if after and after[-1][1]["U_cr_mps"] == 62.0:
            break
    assert after[-1][1]["U_cr_mps"] == 62.0
    st.close()


@pytest.mark.parametrize("n", [1, 7])
def test_structure_step_outputs_equal_their_definitions(cfg, layout, n):
    """StructureStage.step's one-product outputs against their definitions: sensors = SensorSet.response of
    the integrator's state (+ the mean displacement), the motion = the midpoint shapes times [q, q'] (to
    round-off; single steps and blocks)."""
    from skewwind_ros.twin.structure_stage import StructureStage

    st = StructureStage(cfg.replace(aero_mode="nonlinear"), layout)
    ref = StructureStage(cfg.replace(aero_mode="nonlinear"), layout)
    rng = np.random.default_rng(5)
    F = rng.normal(size=(n, layout.n_elements, 6)) * 500.0
    out = st.step(F)
    s = ref.integ.run(F) if n > 1 else ref.integ.step(F[0])
    q, qd, qdd = (np.atleast_2d(x) for x in (s.q, s.qd, s.qdd))
    tol = dict(rtol=0, atol=1e-13)
    sc = np.abs(ref.sset.response(qdd, frame="Gs")).max()
    np.testing.assert_allclose(out.sensors[..., :3] / sc, ref.sset.response(qdd, frame="Gs") / sc, **tol)
    acc_l = ref.sset.response(qdd, frame="sensor")
    np.testing.assert_allclose(out.sensor_accel_local / sc, acc_l / sc, **tol)
    dis = ref.sset.response(q, frame="Gs") + ref.mean_disp
    np.testing.assert_allclose(out.sensors[..., 3:] / np.abs(dis).max(), dis / np.abs(dis).max(), **tol)
    m = np.concatenate([np.einsum("eai,i->ea", ref.modal.phi_mid, q[-1]),
                        np.einsum("eai,i->ea", ref.modal.phi_mid, qd[-1])], axis=-1)
    np.testing.assert_allclose(out.motion / np.abs(m).max(), m / np.abs(m).max(), **tol)
