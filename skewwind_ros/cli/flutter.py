"""Flutter: section or bridge critical speed, direction sweep, live and measured margins; PNG plots."""

from __future__ import annotations

import json
import sys

import numpy as np

from skewwind_ros import theory
from skewwind_ros.cli._args import (
    Parser,
    finite_float,
    nonneg_float,
    number,
    positive_float,
    positive_int,
    report,
)
from skewwind_ros.flutter import (
    FlatPlate3DOF,
    FlatPlateDerivatives,
    critical_speed_section,
    load_derivative_csv,
    selberg_speed,
)
from skewwind_ros.flutter.bridge import (
    DerivativeSE,
    ModalData,
    critical_speed_bridge,
    critical_speed_fast,
    quasi_steady_2d,
    quasi_steady_3d,
    select_modes,
)
from skewwind_ros.flutter.margin import MarginThresholds, flutter_margin_from_wind
from skewwind_ros.flutter.measured import WindowEstimate, measured_margin
from skewwind_ros.flutter.measured_methods import MARGIN_METHODS
from skewwind_ros.flutter.section import solve_k
from skewwind_ros.flutter.sweep import direction_sweep
from skewwind_ros.structure import load_bridge, modal_model


def _limit_threads():
    """One BLAS thread: on the shared 2-core machine the small eigenproblems run faster that way."""
    try:
        from threadpoolctl import threadpool_limits  # lazy: optional dependency (ImportError below)
    except ImportError:  # optional
        return None
    return threadpool_limits(1)


def _derivs(arg: str, outside: str):
    if arg == "flat_plate":
        return FlatPlateDerivatives()
    return load_derivative_csv(arg, outside=outside)


def _section(a) -> int:
    derivs = "flat_plate" if a.derivatives == "flat_plate" else _derivs(a.derivatives, a.outside)
    r = critical_speed_section(
        a.m,
        a.I,
        a.f_h,
        a.f_alpha,
        a.B,
        a.rho,
        zeta=a.zeta,
        derivatives=derivs,
        a=a.a,
        x_alpha=a.x_alpha,
        f_p=a.f_p,
        U_max=a.U_max,
        method=a.method,
    )
    print(r.summary())
    if r.found:
        print(f"U_cr = {r.U_cr:.3f} m/s   f_cr = {r.f_cr:.4f} Hz   mode = {np.round(r.mode, 4)}")
    if a.f_alpha > a.f_h:
        print(f"Selberg (plausibility): {selberg_speed(a.m, a.I, a.f_h, a.f_alpha, a.B, a.rho):.3f} m/s")
    for d in r.diagnostics[:10]:
        print(f"  diagnostic: {d}")
    if a.png and r.method == "p-k":
        r.plot(a.png)
        print(f"damping curves: {a.png}")
    return 0


def _plate(a) -> int:
    plate = FlatPlate3DOF(a.M_a, a.M_b, a.Theta_a, a.Theta_b, a.k, a.c, a.d, a.rho)
    M, D, K = plate.structural()
    print("M~_s (h, alpha, beta) =\n" + np.array2string(M, precision=5))
    print("K~_s =\n" + np.array2string(K, precision=5))
    r = plate.flutter(U_max=a.U_max, n_dof=a.n_dof)
    print(r.summary())
    if r.found:
        rk = solve_k(plate.section_model(a.n_dof), U_max=a.U_max)
        print(
            f"U_cr = {r.U_cr:.3f} m/s   f_cr = {r.f_cr:.4f} Hz   "
            f"(k-method: {rk.U_cr:.3f} m/s, {rk.f_cr:.4f} Hz)"
        )
    if a.png:
        r.plot(a.png)
        print(f"damping curves: {a.png}")
    return 0


def _bridge_setup(a):
    br = load_bridge(a.bridge)
    n = a.n_modes if a.n_modes is not None else (100 if br.kind == "fe" else None)
    mm = modal_model(br, n_modes=n)
    if a.modes == "auto" and br.kind == "fe":
        sel = select_modes(mm.classes, mm.freqs_hz)
    elif a.modes == "auto":
        sel = np.arange(mm.n_modes)
    else:
        sel = np.arange(min(int(a.modes), mm.n_modes))
    md = ModalData.from_modal_model(mm, sel)
    sec = str(br.aero_section[0])
    coeffs = normal = None
    try:
        coeffs = theory.load_coefficients(sec)
        normal = theory.load_normal_coefficients(sec)
    except (ValueError, FileNotFoundError, OSError):
        pass
    return br, md, coeffs, normal


def _bridge(a) -> int:
    br, md, coeffs, normal = _bridge_setup(a)
    b, t = np.deg2rad(a.beta_deg), np.deg2rad(a.theta_deg)
    if a.approach == "3D":
        if coeffs is None:
            print(
                f"skewwind flutter: no 3D coefficient table for section {br.aero_section[0]!r}",
                file=sys.stderr,
            )
            return 2
        se = quasi_steady_3d(br.T_LsGs, coeffs, 1.0, b, t, br.B, a.rho)
    elif a.approach == "2D":
        if normal is None:
            print(
                f"skewwind flutter: no normal-wind table for section {br.aero_section[0]!r}", file=sys.stderr
            )
            return 2
        se = quasi_steady_2d(br.T_LsGs, normal, 1.0, b, t, br.B, br.H, a.rho, a.C_x)
    else:
        se = DerivativeSE.from_wind(_derivs(a.derivatives, a.outside), br.T_LsGs, br.B, 1.0, b, t, a.rho)
    print(
        f"bridge {br.id}: {md.n_modes} modes ({', '.join(sorted(set(md.kinds)))}), {br.n_el} elements, "
        f"{se.name}, beta_G = {a.beta_deg:g} deg, theta_G = {a.theta_deg:g} deg"
    )
    if a.fast and not getattr(se, "frequency_dependent", True):
        r = critical_speed_fast(md, se, U_max=a.U_max)
    else:
        r = critical_speed_bridge(md, se, U_max=a.U_max, beyond=None if a.full_curves else 0.05)
    print(r.summary())
    if r.found:
        part = r.extra["participation"]
        top = np.argsort(part)[::-1][:4]
        print(f"U_cr = {r.U_cr:.3f} m/s   f_cr = {r.f_cr:.4f} Hz   K_cr = {r.K_cr:.4f}   ({r.kind})")
        print(
            "critical mode participation: "
            + ", ".join(
                f"mode {i + 1} ({md.kinds[i]}, {md.omega[i] / 2 / np.pi:.4f} Hz) {100 * part[i]:.1f} %"
                for i in top
            )
        )
    for d in r.diagnostics[:10]:
        print(f"  diagnostic: {d}")
    if a.png:
        r.plot(a.png, title=f"{br.id}: {r.summary()}")
        print(f"damping curves: {a.png}")
    return 0


def _sweep(a) -> int:
    br, md, coeffs, normal = _bridge_setup(a)
    if coeffs is None and normal is None:
        print(f"skewwind flutter: no coefficient tables for section {br.aero_section[0]!r}", file=sys.stderr)
        return 2
    betas = np.arange(0.0, 360.0, a.step_deg)
    print(
        f"bridge {br.id}: {md.n_modes} modes, {betas.size} directions, U_max = {a.U_max:g} m/s ...",
        flush=True,
    )

    def progress(i, n):
        if i % max(1, n // 8) == 0 or i == n:
            print(f"  {i}/{n} directions", flush=True)

    sw = direction_sweep(
        md,
        br.T_LsGs,
        br.B,
        br.H,
        coeffs,
        normal,
        beta_G_deg=betas,
        theta_G=np.deg2rad(a.theta_deg),
        U_max=a.U_max,
        rho=a.rho,
        progress=progress,
    )
    print(sw.table())
    for name in sw.U_flutter:
        u = sw.critical(name)
        if np.isfinite(u).any():
            i = int(np.nanargmin(u))
            print(f"{name}: lowest critical speed {u[i]:.2f} m/s at beta_G = {betas[i]:g} deg")
    print(f"sweep took {sw.seconds:.2f} s")
    if a.png:
        sw.plot_polar(
            a.png,
            title=f"{br.id}: critical speed [m/s] vs beta_G (3D vs 2D, gaps: none below {a.U_max:g} m/s)",
        )
        print(f"polar: {a.png}")
    return 0


def _margin(a) -> int:
    br, md, coeffs, _ = _bridge_setup(a)
    if coeffs is None:
        print(
            f"skewwind flutter: no 3D coefficient table for section {br.aero_section[0]!r}", file=sys.stderr
        )
        return 2
    th = MarginThresholds(warn=a.warn, error=a.error, U_min=a.U_min)
    m = flutter_margin_from_wind(
        md,
        br.T_LsGs,
        br.B,
        coeffs,
        np.full(br.n_el, a.U),
        np.deg2rad(a.beta_deg),
        np.deg2rad(a.theta_deg),
        a.rho,
        th,
    )
    print(m.message)
    return 0 if m.status in ("OK", "NOT_APPLICABLE") else 1


def _read_windows(path: str) -> list[WindowEstimate]:
    """OMA window documents (the modal tracker's ``/skewwind/modal/modes`` JSON): a JSON array, an object with
    ``windows``, or JSON Lines (one document per line). A document without a wind tag is skipped (counted)."""
    try:
        text = open(path, encoding="utf-8").read()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        doc = json.loads(text)
        docs = doc.get("windows") if isinstance(doc, dict) else doc
    except json.JSONDecodeError:
        try:
            docs = [json.loads(line) for line in text.splitlines() if line.strip()]
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: neither JSON nor JSON Lines ({exc})") from None
    if isinstance(docs, dict):
        docs = [docs]
    if not isinstance(docs, list):
        raise ValueError(f"{path}: expected a list of OMA window documents")
    out, skipped = [], []
    for k, d in enumerate(docs):
        try:
            out.append(WindowEstimate.from_dict(d))
        except ValueError as exc:
            skipped.append(f"document {k}: {exc}")
    if skipped:
        print(f"{len(skipped)} window document(s) skipped: " + "; ".join(skipped[:3])
              + (" ..." if len(skipped) > 3 else ""))
    return out


def _measured(a) -> int:
    modes = [int(x) for x in a.modes.split(",") if x.strip()] if a.modes else None
    f_hz = [float(x) for x in a.f_hz.split(",") if x.strip()] if a.f_hz else None
    if modes is None and f_hz is None:
        raise ValueError("give the critical mode(s): --modes (model mode indices) or --f-hz (frequencies)")
    ws = _read_windows(a.windows)
    sector = None if a.direction_deg is None else (np.deg2rad(a.direction_deg), np.deg2rad(a.sector_deg))
    r = measured_margin(ws, model_modes=modes, f_hz=f_hz, indicator=a.indicator, variable=a.variable,
                        degree=a.degree, sector=sector, U_min=a.U_min, level=a.level, max_ratio=a.max_ratio,
                        weights=a.weights, U_min_rel=a.U_min_rel, method=a.method)
    print(f"{len(ws)} windows read from {a.windows}")
    for n in r.notes:
        print(f"  {n}")
    print(r.summary())
    if a.U_pred is not None and r.usable:
        agree = r.U_lo <= a.U_pred <= r.U_hi
        print(f"predicted U_cr {a.U_pred:.1f} m/s: {'inside' if agree else 'OUTSIDE'} the measured interval")
    if a.png:
        r.plot(a.png, U_cr_predicted=a.U_pred)
        print(f"plot: {a.png}")
    return 0 if r.usable else 1


def _measured_parser(sub) -> Parser:
    """The ``measured`` subcommand: the measured margin of OMA windows (flutter/measured.py)."""
    m = sub.add_parser("measured", help="measured flutter margin: OMA damping vs wind speed extrapolated")
    m.add_argument("windows",
                   help="OMA window documents (JSON array or JSON Lines of /skewwind/modal/modes)")
    m.add_argument("--modes", default="",
                   help="model mode index(es) of the critical mode or pair, e.g. 3 or 2,5")
    m.add_argument("--f-hz", default="", help="reference frequency(ies) [Hz] instead, e.g. 0.1,0.278")
    m.add_argument("--method", choices=tuple(MARGIN_METHODS), default=None,
                   help="a named regression instead of --indicator/--variable/--degree/--weights/--U-min-rel "
                        "(docs/flutter.md 'Which regression'): zw_line_u validated on the twin's "
                        "quasi-steady aerodynamics, zw_quadratic on the Theodorsen flat plate; without it "
                        "and them: zw_quadratic for a pair, damping_line_u for one mode")
    m.add_argument("--indicator", choices=("damping", "decay_rate", "zw"), default=None,
                   help="default: damping for one mode, zw (Zimmerman-Weissenburger) for a pair")
    m.add_argument("--variable", choices=("U", "U2"), default=None, help="regression variable (default U)")
    m.add_argument("--degree", type=int, choices=(1, 2), default=None,
                   help="polynomial degree (default 1 for damping, 2 for zw)")
    m.add_argument("--direction-deg", type=finite_float, default=None,
                   help="centre of the direction sector, wind from [deg] (default: all windows)")
    m.add_argument("--sector-deg", type=number(float, gt=0, le=180, unit="deg"), default=30.0,
                   help="half width of the sector [deg]")
    m.add_argument("--U-min", type=nonneg_float, default=0.0, help="leave out slower windows [m/s]")
    m.add_argument("--weights", choices=("stated", "pooled"), default=None,
                   help="each window's own variance (default), or pooled over the windows within 5 %% of its "
                        "speed")
    m.add_argument("--U-min-rel", type=number(float, ge=0, lt=1), default=None,
                   help="leave out the windows below this fraction of the highest speed (default 0)")
    m.add_argument("--level", type=number(float, ge=0.5, lt=1), default=0.95, help="confidence level")
    m.add_argument("--max-ratio", type=number(float, gt=1), default=2.0,
                   help="refuse an extrapolation beyond this multiple of the highest measured speed")
    m.add_argument("--U-pred", type=positive_float, default=None, help="predicted U_cr to compare [m/s]")
    m.add_argument("--png", default="measured_margin.png", help="output PNG ('' for none)")
    m.set_defaults(fn=_measured)
    return m


def _section_parser(sub) -> Parser:
    """The ``section`` subcommand: a typical section (its own options; shared ones in _shared_options)."""
    s = sub.add_parser("section", help="typical-section flutter (p-k or k-method)")
    s.add_argument(
        "--m", type=positive_float, default=22740.0, help="mass per length [kg/m] (default Great Belt East)"
    )
    s.add_argument("--I", type=positive_float, default=2.47e6,
                   help="inertia per length about the axis [kg m^2/m]")
    s.add_argument("--f-h", type=positive_float, default=0.100, help="heave frequency [Hz]")
    s.add_argument("--f-alpha", type=positive_float, default=0.278, help="torsion frequency [Hz]")
    s.add_argument("--B", type=positive_float, default=31.0, help="deck width [m]")
    s.add_argument("--zeta", type=number(float, ge=0, lt=1), default=0.0, help="structural damping ratio [-]")
    s.add_argument("--a", type=finite_float, default=0.0, help="elastic axis aft of mid chord [half chords]")
    s.add_argument("--x-alpha", type=finite_float, default=0.0,
                   help="centre of mass aft of the axis [half chords]")
    s.add_argument("--f-p", type=positive_float, default=None,
                   help="adds the sway DOF with this frequency [Hz]")
    s.add_argument("--method", choices=("pk", "k"), default="pk")
    s.set_defaults(fn=_section)
    return s


def _plate_parser(sub) -> Parser:
    """The ``plate`` subcommand: the flat-plate paper's 3-DOF plate."""
    f = sub.add_parser("plate", help="the flat-plate paper's 3-DOF plate (heave, pitch, flap)")
    f.add_argument("--M-a", type=positive_float, default=6.0, help="front plate mass [kg/m]")
    f.add_argument("--M-b", type=positive_float, default=2.0, help="rear plate mass [kg/m]")
    f.add_argument("--Theta-a", type=positive_float, default=0.02, help="front plate inertia [kg m^2/m]")
    f.add_argument("--Theta-b", type=positive_float, default=0.005, help="rear plate inertia [kg m^2/m]")
    f.add_argument("--k", type=positive_float, default=4000.0,
                   help="stiffness of each of the 3 springs [N/m/m]")
    f.add_argument("--c", type=positive_float, default=0.25, help="half chord [m]")
    f.add_argument("--d", type=nonneg_float, default=0.0, help="damper of each spring [N s/m/m]")
    f.add_argument("--n-dof", type=int, choices=(2, 3), default=3, help="3 = with flap, 2 = flap locked")
    f.add_argument("--U-max", type=positive_float, default=100.0, help="highest wind speed searched [m/s]")
    f.add_argument("--png", default="flutter_damping.png", help="output PNG ('' for none)")
    f.set_defaults(fn=_plate)
    return f


def _bridge_parser(sub) -> Parser:
    """The ``bridge`` subcommand: multimode bridge flutter for one direction."""
    b = sub.add_parser("bridge", help="multimode bridge flutter for one wind direction")
    b.add_argument(
        "--approach",
        choices=("3D", "2D", "derivatives"),
        default="3D",
        help="3D quasi-steady skew wind, 2D normal projection, or Scanlan derivatives (--derivatives)",
    )
    b.add_argument("--beta-deg", type=finite_float, default=0.0,
                   help="global wind direction beta_G [deg] (eq. 10)")
    b.add_argument("--fast", action="store_true", help="eigenvalue scan without mode tracking (quasi-steady)")
    b.add_argument("--full-curves", action="store_true", help="damping curves up to U_max")
    b.set_defaults(fn=_bridge)
    return b


def _sweep_parser(sub) -> Parser:
    """The ``sweep`` subcommand: critical speed over 360 deg."""
    w = sub.add_parser("sweep", help="U_cr over 360 deg, 3D vs 2D, polar PNG")
    w.add_argument("--step-deg", type=number(float, gt=0, le=360, unit="deg"), default=5.0,
                   help="direction step [deg] (5 -> 72 directions)")
    w.set_defaults(fn=_sweep)
    return w


def _margin_parser(sub) -> Parser:
    """The ``margin`` subcommand: the live-twin flutter margin of a mean wind."""
    g = sub.add_parser("margin", help="flutter margin of a homogeneous mean wind (live-twin definition)")
    g.add_argument("--U", type=nonneg_float, required=True, help="current mean wind speed [m/s]")
    g.add_argument("--beta-deg", type=finite_float, default=0.0, help="global wind direction beta_G [deg]")
    g.add_argument("--warn", type=positive_float, default=1.5)
    g.add_argument("--error", type=positive_float, default=1.25)
    g.add_argument("--U-min", type=positive_float, default=5.0, help="not applicable below this speed [m/s]")
    g.set_defaults(fn=_margin)
    return g


def _shared_options(s: Parser, f: Parser, b: Parser, w: Parser, g: Parser) -> None:
    """The options several subcommands share (added after their own: the order of ``--help``)."""
    for p in (b, w, g):
        p.add_argument(
            "--bridge", default=None, help="bridge name or YAML path (default: the default bridge)"
        )
        p.add_argument(
            "--n-modes",
            type=positive_int,
            default=None,
            help="modes computed (default 100 for FE models, all for imported/section models)",
        )
        p.add_argument("--modes", default="auto", help="'auto' (selection by kind) or the first N modes")
        p.add_argument("--theta-deg", type=number(float, gt=-90, lt=90, unit="deg"), default=0.0,
                       help="mean wind inclination theta_G [deg]")
    for p in (s, b):
        p.add_argument("--derivatives", default="flat_plate", help="'flat_plate' or a derivative CSV table")
        p.add_argument(
            "--outside",
            choices=("raise", "hold", "quasi-steady"),
            default="hold",
            help="table behaviour outside its reduced-velocity range",
        )
    for p in (s, f, b, w, g):
        p.add_argument("--rho", type=positive_float, default=1.25, help="air density [kg/m^3]")
    for p in (b, w):
        p.add_argument(
            "--C-x",
            type=nonneg_float,
            default=None,
            help="axial friction coefficient of the +1D part of the 2D approach (eq. 119); default none",
        )
    for p, default in ((s, "flutter_damping.png"), (b, "flutter_damping.png"), (w, "flutter_polar.png")):
        p.add_argument("--png", default=default, help="output PNG ('' for none)")
    for p, default in ((b, 150.0), (w, 150.0)):
        p.add_argument("--U-max", type=positive_float, default=default,
                       help="highest wind speed searched [m/s]")
    s.add_argument("--U-max", type=positive_float, default=None, help="highest wind speed searched [m/s]")


def main(argv: list[str] | None = None) -> int:
    ap = Parser(prog="skewwind flutter", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    _shared_options(_section_parser(sub), _plate_parser(sub), _bridge_parser(sub), _sweep_parser(sub),
                    _margin_parser(sub))
    _measured_parser(sub)
    a = ap.parse_args(argv)
    limiter = _limit_threads()
    try:
        return int(a.fn(a) or 0)
    except ValueError as exc:
        return report("skewwind flutter", exc)
    finally:
        if limiter is not None:
            limiter.restore_original_limits()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
