"""The IABSE TG3.1 step-2a benchmark bridge, rebuilt through the project's public API.

A Great Belt East-like suspension bridge (2696 m, 71 deck nodes, 12 dry modes, BB3 section) under normal wind;
inputs and reference values from ``../shared/data/iabse-2a/case.json`` (read at run time, never copied into
the repository; sources and licence in that folder's README: IABSE TG3.1, Diana et al., SEI 2019-2020, as
encoded in the tests of the MIT-licensed ``wawi`` package, K. A. Kvale 2025).

What the case fixes, and how it maps onto this project (``reading='consistent'``, the default):

* Modes: the mode-shape matrix (node-major, [ux, uy, uz, rx, ry, rz]) with its modal masses becomes an
  ``imported_modes`` bridge (:mod:`skewwind_ros.structure.imported`); frequencies ``sqrt(k/m)``, 0.3 %
  damping. The section masses in the bridge file only classify the modes (Great Belt East orders of
  magnitude, an assumption of this module).
* **The file's rotations are left-handed with respect to its x, y, z**: the reference code's self-excited
  forces (``K_from_ad``: ``f_z = -1/2 rho U^2 K^2 B H3 rx`` with the file's flipped H3 = -raw H3 < 0, likewise
  P3, A5 ...) are physical only if +rx is nose-UP for wind along +y, i.e. a rotation about -x. The project's
  Gs is right-handed, so the rotations are negated on import (:data:`ROTATION_SIGN`). This fixes the sign of
  the lateral-torsional coupling inside the torsional modes 9 and 11 (2-10 m of lateral motion per rad)
  relative to the aerodynamic moment and the drag-pitch coupling.
* Static coefficients: ``Cd``, ``dCd`` are normalised by the depth D = 4 m, ``Cl``, ``dCl`` by B = 31 m,
  slopes per rad of the angle of attack (nose-up). The moment coefficient of the file is NOSE-DOWN positive
  (``dCm = -1.22``; the derivatives' A3* > 0 and A5* = -2 C_M/K confirm C_M' = +1.22 nose-up): here
  ``C_M = -Cm``, ``C_M' = -dCm`` (the 2D approach's moment about A is nose-up, docs/theory.md).
* Derivatives: ``values_raw`` are in a convention with heave and lift positive UP (alpha nose-up, p and D
  downwind): every quasi-static limit checks, e.g. raw H3* = +C_L'/K^2, raw P3* = C_D'/K^2, raw
  P5* = (C_L - C_D')/K (drag from an upward heave velocity), raw H5* = -2 C_L/K, raw A5* = -2 C_M/K.
  Scanlan's convention of this project (h, L down) flips the terms coupling h or L with something else:
  H2, H3, H5, H6, A1, A4, P5, P6 (:data:`RAW_TO_SCANLAN`).
* Reduced velocity of the file ``v = U/(omega B)``; the tables here take ``V_r = U/(f B) = 2 pi v``.
* Turbulence: von Karman u, w (I_u = 0.1, I_w = 0.05, L = 200 m, 20 m), Davenport coherence (C_uy = 10,
  C_wy = 6.5, C_uz = 10, C_wz = 3), rho = 1.22 kg/m^3, admittance ``chi(fB/U)`` of the file applied to
  every buffeting term (as the reference code does: the factor multiplies the load matrix).

``reading='literal'`` is the first rebuild's reading (issue 16): rotations taken as right-handed, the file's
``sign_flip_applied_in_test`` values (the reference code's own convention) read as Scanlan's, ``C_M = -Cm``.
Its flutter speed is right (the derivative flips and the rotation sign compensate), but the buffeting moment
then acts on the torsional modes' lateral content with the wrong sign: lateral RMS +24 % (0.377 m at 45 m/s).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import json
from pathlib import Path
import tempfile
import time

import numpy as np

from skewwind_ros import theory
from skewwind_ros.bench._process import timed
from skewwind_ros.bench.structure import aim_verdict
from skewwind_ros.flutter.bridge import DerivativeSE, ModalAero, ModalData, critical_speed_bridge
from skewwind_ros.flutter.derivatives import TabulatedDerivatives
from skewwind_ros.structure import buffeting_response_fd, load_bridge, modal_model
from skewwind_ros.structure.aeroelastic import wind_element_matrices
from skewwind_ros.structure.grid import FrequencyGrid, response_grid
from skewwind_ros.structure.imported import ModesData, validate_modes
from skewwind_ros.wind.coherence import cross_spectral_blocks
from skewwind_ros.wind.config import Storm

__all__ = ["CASE_FILE", "IabseCase", "case_available", "load_case", "scanlan_derivatives", "build",
           "admittance", "rms_response", "wawi_grid_hz", "converged_grid", "IABSE_POINTS_PER_PEAK", "storm",
           "normal_coefficients", "RAW_TO_SCANLAN", "ROTATION_SIGN", "READINGS"]

#: ``../shared/data/iabse-2a/case.json`` beside the checkout (CI has ../shared there).
CASE_FILE = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "iabse-2a" / "case.json"
#: Derivatives whose raw (heave/lift up) value changes sign in Scanlan's convention (h, L down).
RAW_TO_SCANLAN = frozenset({"H2", "H3", "H5", "H6", "A1", "A4", "P5", "P6"})
#: Factor on the file's rotation DOFs (rx, ry, rz) to turn them into right-handed Gs rotations.
ROTATION_SIGN = -1.0
READINGS = ("consistent", "literal")
B_DECK, D_DECK = 31.0, 4.0  # [m], the case's section (also in case.json)
#: Section masses used ONLY to classify the imported modes (Great Belt East orders of magnitude) [kg/m, kg m].
_M_PER_M, _IM_PER_M = 22740.0, 2.47e6


def case_available(path: Path | None = None) -> bool:
    """Whether the shared case file exists."""
    return (CASE_FILE if path is None else Path(path)).is_file()


def load_case(path: Path | None = None) -> dict:
    """The ``step_2a`` part of case.json (plain dict, SI units)."""
    p = CASE_FILE if path is None else Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"IABSE step-2a case not found at {p} (expected ../shared/data/iabse-2a "
                                "beside the checkout)")
    return json.loads(p.read_text())["step_2a"]


def scanlan_derivatives(case: dict, reading: str = "consistent") -> TabulatedDerivatives:
    """The BB3 derivative table in Scanlan's convention (module docstring), ``outside='quasi-steady'``.

    ``reading='literal'``: the file's own flips read as if they were Scanlan's (module docstring).
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    ad = case["aerodynamic_derivatives"]
    v = np.asarray(ad["v_grid"], float)
    flips = RAW_TO_SCANLAN if reading == "consistent" else frozenset(ad["sign_flip_applied_in_test"])
    vals = {n: (-1.0 if n in flips else 1.0) * np.asarray(x, float) for n, x in ad["values_raw"].items()}
    return TabulatedDerivatives(V_r=2 * np.pi * v, values=vals, outside="quasi-steady",
                                source="IABSE TG3.1 step 2a, BB3 (via wawi tests)", name="BB3")


def normal_coefficients(case: dict) -> theory.NormalCoefficients:
    """Linear C_D (by D), C_L (by B), C_M (by B^2, nose-up) versus the angle of attack, +-10 deg."""
    s = case["section"]
    t = np.radians(np.linspace(-10.0, 10.0, 5))
    return theory.NormalCoefficients(theta=t, C_D=s["Cd"] + s["dCd"] * t, C_L=s["Cl"] + s["dCl"] * t,
                                     C_M=-(s["Cm"] + s["dCm"] * t), source="IABSE step 2a BB3 (linear)")


def _modes(case: dict, reading: str = "consistent") -> ModesData:
    st = case["structure"]
    nodes = np.asarray(st["node_matrix_[id,x,y,z]"], float)
    m = np.asarray(st["modal_mass"], float)
    f = np.sqrt(np.asarray(st["modal_stiffness"], float) / m) / (2 * np.pi)
    phi = np.asarray(st["phi_full_426x12"], float).reshape(nodes.shape[0], 6, m.size)
    if reading == "consistent":
        phi[:, 3:] *= ROTATION_SIGN
    return validate_modes("case.json step_2a", nodes[:, 1:4], f, m, phi, np.full(m.size, st["zeta"]))


def _write_bridge(case: dict, folder: Path, reading: str) -> Path:
    data = _modes(case, reading)
    np.savez(folder / "iabse_2a_modes.npz", node_xyz_m=data.xyz, freqs_hz=data.freqs_hz,
             modal_masses=data.modal_masses, phi=data.phi, damping_ratios=data.damping_ratios)
    y = folder / "iabse_2a.yaml"
    y.write_text(f"""id: iabse_2a
kind: imported_modes
description: IABSE TG3.1 step 2a (Great Belt East-like suspension bridge), built from ../shared at run time
sources:
  - "IABSE TG3.1 benchmark (Diana et al., SEI 2019-2020) as encoded in the wawi tests (MIT), case.json"
  - "section masses only classify the modes (Great Belt East orders of magnitude, assumption)"
modes_file: iabse_2a_modes.npz
sections:
  - {{id: bb3, m_kg_per_m: {_M_PER_M}, Im_kgm2_per_m: {_IM_PER_M}, B_m: {B_DECK}, H_m: {D_DECK},
     aero_section: bb3}}
element_sections: bb3
damping: {{type: modal, ratio: {case['structure']['zeta']}}}
""")
    return y


@dataclass
class IabseCase:
    """The rebuilt case: modal model, derivative table, 2D coefficients, reference values.

    Attributes: ``case`` (dict of case.json), ``bridge``, ``modal`` (ModalModel, 12 modes), ``derivs``
    (TabulatedDerivatives, Scanlan), ``normal`` (NormalCoefficients), ``rho`` [kg/m^3], ``mid``,
    ``quarter`` (0-based node indices).
    """

    case: dict
    bridge: object
    modal: object
    derivs: TabulatedDerivatives
    normal: theory.NormalCoefficients
    rho: float
    mid: int
    quarter: int
    _tmp: object = None

    def modal_data(self, rule: str = "consistent") -> ModalData:
        """The modes for the flutter solver: 'consistent' (2-point Gauss, ``from_modal_model``) or
        'midpoint' (the structure package's default spreading of K_AE/C_AE)."""
        mm = self.modal
        if rule == "consistent":
            return ModalData.from_modal_model(mm)
        return ModalData.midpoint(mm.omega, mm.zeta, mm.modal_mass, mm.phi_mid, self.bridge.L,
                                  tuple(str(k) for k in mm.classes))

    def self_excited(self, U: float = 1.0) -> DerivativeSE:
        """Derivative self-excited forces of the normal wind (beta_G = 0: wind along +Y) at speed U."""
        br = self.bridge
        return DerivativeSE.from_wind(self.derivs, br.T_LsGs, br.B, U, 0.0, 0.0, self.rho)


def build(path: Path | None = None, reading: str = "consistent") -> IabseCase:
    """Rebuild the case from case.json (a temporary bridge file is written and read back); ``reading``:
    'consistent' (default) or 'literal' (module docstring)."""
    case = load_case(path)
    derivs = scanlan_derivatives(case, reading)
    tmp = tempfile.TemporaryDirectory(prefix="skewwind_iabse_")  # lives as long as the case (its bridge file)
    br = load_bridge(_write_bridge(case, Path(tmp.name), reading))
    mm = modal_model(br)
    st = case["structure"]
    return IabseCase(case=case, bridge=br, modal=mm, derivs=derivs,
                     normal=normal_coefficients(case), rho=float(case["wind"]["rho_kg_m3"]),
                     mid=int(st["midspan_node"]) - 1, quarter=int(st["quarter_span_node"]) - 1, _tmp=tmp)


def admittance(f_hz, U: float, B: float = B_DECK) -> np.ndarray:
    """The case's admittance factor ``2 (7 fr - 1 + exp(-7 fr)) / (7 fr)^2``, ``fr = f B / U`` (-> 1 at 0)."""
    x = 7.0 * np.asarray(f_hz, float) * B / U
    with np.errstate(invalid="ignore", divide="ignore"):
        a = 2.0 * (x - 1.0 + np.exp(-x)) / x**2
    return np.where(x < 1e-6, 1.0 - x / 3.0, a)


def wawi_grid_hz() -> np.ndarray:
    """The reference code's integration grid, ``omega = linspace(1e-4, 4, 3000)`` rad/s, in Hz."""
    return np.linspace(1e-4, 4.0, 3000) / (2 * np.pi)


def storm(case: dict, U: float) -> Storm:
    """The turbulence of the case as a :class:`~skewwind_ros.wind.config.Storm` (wind along +Y)."""
    w = case["wind"]
    return Storm(U=U, direction_from=np.pi / 2, azimuth_X=0.0, profile="uniform", I=(w["Iu"], 1e-9, w["Iw"]),
                 L=(w["Lux_m"], 1.0, w["Lwx_m"]), spectrum="von_karman",
                 coherence_C=((0.0, w["Cuy"], w["Cuz"]), (0.0, 1.0, 1.0), (0.0, w["Cwy"], w["Cwz"])))


def _aero(c: IabseCase, U: float):
    """Callables ``f -> K_ae(f), C_ae(f)`` (n_f, nm, nm) of the derivative self-excited forces at speed U."""
    ma = ModalAero(c.modal_data('midpoint'), c.self_excited(U))

    def K(f):
        return ma.modal_matrices(1.0, 2 * np.pi * np.asarray(f, float))[0]

    def C(f):
        return ma.modal_matrices(1.0, 2 * np.pi * np.asarray(f, float))[1]

    return K, C


#: points per peak of :func:`converged_grid`: the six RMS values within 0.2 % of the 3000-frequency grid at
#: 15-60 m/s (0.44 % at the structural default 2; test/structure/test_iabse_2a.py)
IABSE_POINTS_PER_PEAK = 3.0


def converged_grid(c: IabseCase, U: float, points_per_peak: float = IABSE_POINTS_PER_PEAK) -> FrequencyGrid:
    """The peak-resolving grid (structure/grid.py) of the case at speed U, in wind, on the reference code's
    range ``[0, 4 rad/s]`` (the same integral as :func:`wawi_grid_hz`, with ~10x fewer frequencies)."""
    K, C = _aero(c, U)
    return response_grid(c.modal, K, C, f_max=float(wawi_grid_hz()[-1]), points_per_peak=points_per_peak)


def rms_response(c: IabseCase, U: float, freqs_hz=None, self_excited: bool = True) -> dict:
    """Buffeting RMS at midspan and quarter span through ``buffeting_response_fd``.

    ``freqs_hz``: None (the reference code's 3000-frequency grid, :func:`wawi_grid_hz`), ``'converged'``
    (:func:`converged_grid`), a FrequencyGrid or an array of frequencies [Hz] (trapezoidal rule).

    Returns a dict with ``'mid'`` and ``'quarter'`` -> (lateral [m], vertical [m], torsion as edge
    displacement theta B/2 [m]) and the FDResult as ``'result'``.
    """
    br, mm = c.bridge, c.modal
    if isinstance(freqs_hz, str):
        if freqs_hz != "converged":
            raise ValueError(f"freqs_hz: expected None, 'converged', a FrequencyGrid or an array, got "
                             f"{freqs_hz!r}")
        freqs_hz = converged_grid(c, U)
    grid = freqs_hz if isinstance(freqs_hz, FrequencyGrid) else None
    f = wawi_grid_hz() if freqs_hz is None else (grid.freqs_hz if grid is not None
                                                 else np.asarray(freqs_hz, float))
    wm = wind_element_matrices(br, U, 0.0, coeffs=c.normal, rho=c.rho, approach="2d")
    A = admittance(f, U)[:, None, None, None] * wm.A_b[None]  # (n_f, n_el, 6, 3) Gs, input u, v, w in Gw
    st = storm(c.case, U)

    def S_aa(fc):
        return cross_spectral_blocks(fc, br.mid, st)  # (3, nc, n_el, n_el)

    K = C = None
    if self_excited:
        Kf, Cf = _aero(c, U)
        K, C = Kf(f), Cf(f)
    res = buffeting_response_fd(mm, A, S_aa, f if grid is None else grid, T_GsGw=None, K_ae=K, C_ae=C,
                                S_layout="cf")
    sd = res.std_nodes
    out = {k: (float(sd[i, 1]), float(sd[i, 2]), float(sd[i, 3] * B_DECK / 2))
           for k, i in (("mid", c.mid), ("quarter", c.quarter))}
    out["result"] = res
    return out


#: issue 16's aims for this case: the buffeting RMS call [s] (with >= 10x the wawi figure it quotes, measured
#: on this machine class: 2.65 s) and the multimode flutter solve [s], CPU time, one BLAS thread
RMS_AIM_S = 0.2
WAWI_RMS_S = 2.65
FLUTTER_AIM_S = 0.03


def main(argv: list[str] | None = None) -> int:
    """``skewwind bench iabse``: the rebuilt case against the benchmark's reference values (accuracy row),
    and the buffeting RMS on the converged grid against the reference code's 3000-frequency grid (speed row).

    Prints, per speed, the RMS at midspan and quarter span (lateral, vertical, torsion as edge
    displacement) of the project and the benchmark as ratios; then per speed the converged-grid call
    (grid + response, median) against the 3000-frequency call, the largest relative difference of the six
    RMS values and the CPU and wall ratios; the first rebuild's literal reading at 45 m/s, and U_cr.
    """
    ap = argparse.ArgumentParser(prog="skewwind bench iabse", description=main.__doc__)
    ap.add_argument("--quick", action="store_true", help="45 m/s only")
    ap.add_argument("--repeat", type=int, default=5, help="calls per timing (median)")
    a = ap.parse_args(argv)
    if not case_available():
        print(f"IABSE step-2a case not found at {CASE_FILE}: nothing to run")
        return 0
    c = build()
    rms = c.case["expected"]["rms"]
    speeds = [45] if a.quick else rms["U_m_s"]
    print("IABSE TG3.1 step 2a, RMS [m] project / benchmark (lateral, vertical, torsion edge), 3000 freqs")
    ref = {}
    for U in speeds:
        i = rms["U_m_s"].index(U)
        r = ref[U] = rms_response(c, float(U))
        for where, key in (("mid", "midspan_[lateral,vertical,torsion_edge]_m"),
                           ("quarter", "quarter_span_[lateral,vertical,torsion_edge]_m")):
            cells = "  ".join(f"{p:.4f}/{q:.3f} ({p / q:.3f})" for p, q in zip(r[where], rms[key][i]))
            print(f"  U = {U:2d} m/s {where:7s}: {cells}")
    rep = max(1, a.repeat)
    print(f"buffeting RMS call, converged grid (grid + response, {IABSE_POINTS_PER_PEAK:g} points per peak) "
          f"vs the reference code's 3000-frequency linear grid, medians of {rep} (baseline: the project's "
          "own 3000-frequency run; wawi's buffeting path is not driven here, it needs wawi's element model: "
          "issue 16 measured wawi 2.65 s on this case)")
    for U in speeds:
        _, w3, c3 = timed(lambda U=U: rms_response(c, float(U)), max(1, rep // 2))
        r, wg, cg = timed(lambda U=U: rms_response(c, float(U), "converged"), rep)
        d = max(abs(r[k][j] / ref[U][k][j] - 1) for k in ("mid", "quarter") for j in range(3))
        n = r["result"].freqs_hz.size
        print(f"  U = {U:2d} m/s: 3000 freqs {1e3 * c3:6.0f} ms CPU ({1e3 * w3:6.0f} wall); converged {n:3d} "
              f"freqs {1e3 * cg:5.1f} ms CPU ({1e3 * wg:5.1f} wall); max |RMS diff| {100 * d:.2f} % "
              f"(grid's own estimate {100 * r['result'].convergence.max_err():.2f} %); ratio {c3 / cg:4.0f}x "
              f"CPU, {w3 / wg:4.0f}x wall; {aim_verdict(cg, RMS_AIM_S, 's CPU')} and >= 10x wawi's "
              f"{WAWI_RMS_S:g} s: {'met' if WAWI_RMS_S / cg >= 10 else 'NOT met'} ({WAWI_RMS_S / cg:.0f}x)")
    lit = rms_response(build(reading="literal"), 45.0)["mid"]
    print(f"  literal reading (issue 16), 45 m/s midspan lateral: {lit[0]:.4f} m "
          "(benchmark 0.316, peer 0.304)")
    md, se = c.modal_data(), c.self_excited()
    t0 = time.perf_counter()
    f = critical_speed_bridge(md, se, U_max=150.0)
    t_first = time.perf_counter() - t0
    _, wf, cf = timed(lambda: critical_speed_bridge(md, se, U_max=150.0), max(rep, 7))
    print(f"  U_cr = {f.U_cr:.2f} m/s (benchmark {c.case['expected']['flutter']['U_cr_m_s']}), first call "
          f"{1e3 * t_first:.0f} ms wall (with the 18-derivative modal basis), then median {1e3 * cf:.1f} ms "
          f"CPU ({1e3 * wf:.1f} wall); {aim_verdict(cf, FLUTTER_AIM_S, 'ms CPU', 1e3)}")
    return 0
