"""The named regressions of the measured margin (flutter/measured_methods.py) and where they are chosen: the
twin's config key ``twin.flutter.measured_method`` (default ``zw_line_u``), the flutter monitor's
``MeasuredStage`` and ``skewwind flutter measured --method``.

The synthetic pair below has a ZW margin that rises to 6 m/s and then falls (the shape of the twin's
quasi-steady model, docs/flutter.md): the line above a third of the highest speed and the quadratic over all
windows extrapolate to 59 and 39 m/s, with intervals that do not overlap, so a stage that used the other
method than the configured one fails the test.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from skewwind_ros.configkit import ConfigError
from skewwind_ros.flutter.measured import WindowEstimate, measured_margin, zw_margin
from skewwind_ros.flutter.measured_methods import MARGIN_METHODS, margin_method
from skewwind_ros.twin.config import load_twin_config, twin_config_from_dict

U_WIN = np.repeat(np.linspace(5.0, 30.0, 8), 3)  # three windows at each of 8 speeds [m/s]
#: the keywords each method stands for, written out (the independent route)
EXPLICIT = {"zw_line_u": {"degree": 1, "U_min_rel": 1 / 3, "weights": "pooled"},
            "zw_quadratic": {"degree": 2}}


def _pair(U: float) -> tuple[float, float, float, float]:
    """(f1 [Hz], zeta1, f2 [Hz], zeta2) of the synthetic pair at U [m/s]: heave damping growing, torsion
    damping and frequency falling."""
    return 0.1, 0.005 + 0.0004 * U, 0.278 * (1 - 0.2 * (U / 50) ** 2), 0.005 * (1 - U / 50)


def _doc(k: int, U: float) -> dict:
    """A window document as the modal tracker publishes it (both modes paired: model modes 0 and 1)."""
    f1, z1, f2, z2 = _pair(U)
    return {"window": k, "t_start_s": 600.0 * k, "t_end_s": 600.0 * (k + 1),
            "wind": {"U_mps": float(U), "direction_from_deg": 270.0, "samples": 100},
            "modes": [{"f_hz": f1, "f_std_hz": 1e-4, "zeta": z1, "zeta_std": 5e-4, "model": {"mode": 0}},
                      {"f_hz": f2, "f_std_hz": 1e-4, "zeta": z2, "zeta_std": 2e-4, "model": {"mode": 1}}]}


def _windows() -> list[WindowEstimate]:
    return [WindowEstimate.from_dict(_doc(k, u)) for k, u in enumerate(U_WIN)]


def _explicit(name: str):
    return measured_margin(_windows(), model_modes=(0, 1), **EXPLICIT[name])


def test_the_synthetic_pair_separates_the_methods():
    """F rises to its peak near 6 m/s and then falls; the two regressions' intervals are disjoint."""
    F = np.array([zw_margin(*_pair(u)) for u in np.linspace(5.0, 30.0, 8)])
    assert np.argmax(F) == 1 and np.all(np.diff(F[1:]) < 0)
    line, quad = _explicit("zw_line_u"), _explicit("zw_quadratic")
    assert line.usable and quad.usable and quad.U_hi < line.U_lo
    # MEASURED: line 59.4 m/s [54.1, 66.3], quadratic 38.6 m/s [37.7, 39.6]
    assert line.U_cr == pytest.approx(59.4, abs=0.1) and quad.U_cr == pytest.approx(38.6, abs=0.1)


def test_a_named_method_is_the_keywords_it_stands_for():
    """``method=`` gives the result of its keywords written out and names itself; without a method or
    keywords the library default is named; a method with its own keywords, an unknown name or a method for
    the wrong number of modes is refused with the choices."""
    for name, kw in EXPLICIT.items():
        r = measured_margin(_windows(), model_modes=(0, 1), method=name)
        e = _explicit(name)
        assert r.method == name and e.method == ""
        assert r.U_cr == e.U_cr and (r.U_lo, r.U_hi) == (e.U_lo, e.U_hi)
        assert r.summary().startswith(f"measured flutter margin ({name}: zw vs U, degree {kw['degree']}")
        assert r.to_dict()["method"] == name and e.to_dict()["method"] is None
    assert measured_margin(_windows(), model_modes=(0, 1)).method == "zw_quadratic"
    assert measured_margin(_windows(), model_modes=(1,)).method == "damping_line_u"
    with pytest.raises(ValueError, match=r"method must be one of \['zw_line_u', 'zw_quadratic', "
                                         r"'damping_line_u'\], got 'zw_line'"):
        measured_margin(_windows(), model_modes=(0, 1), method="zw_line")
    with pytest.raises(ValueError, match=r"method 'zw_line_u' sets \['degree'\] itself"):
        measured_margin(_windows(), model_modes=(0, 1), method="zw_line_u", degree=2)
    with pytest.raises(ValueError, match=r"'zw_line_u' \(zw\) needs 2 critical mode\(s\), 1 given "
                                         r"\(methods for 1: \['damping_line_u'\]\)"):
        measured_margin(_windows(), model_modes=(1,), method="zw_line_u")
    assert all(m.validated for m in MARGIN_METHODS.values())
    assert margin_method("damping_line_u").keywords() == {
        "indicator": "damping", "degree": 1, "variable": "U", "weights": "stated", "U_min_rel": 0.0}


def _stage(method: str | None):
    """A flutter stage stand-in: the twin config (with ``measured_method`` when given) and a flat polar
    (U_cr 45 m/s in every direction) at azimuth 0."""
    flutter = {} if method is None else {"measured_method": method}
    cfg = twin_config_from_dict({"twin": {"flutter": flutter}, "wind": {"U": 30.0}})
    return SimpleNamespace(cfg=cfg, beta_G=np.radians(np.arange(0.0, 360.0, 90.0)), U_cr_3d=np.full(4, 45.0),
                           layout=SimpleNamespace(bridge=SimpleNamespace(gs_azimuth_deg=0.0)))


@pytest.mark.parametrize("method", [None, "zw_line_u", "zw_quadratic"])
def test_the_measured_stage_uses_the_configured_method(method):
    """twin.MeasuredStage estimates by ``twin.flutter.measured_method`` (default zw_line_u) and names it in
    its report, its status values and its message."""
    from skewwind_ros.twin.flutter_stage import MeasuredStage

    name = method or "zw_line_u"
    ms = MeasuredStage(_stage(method), [0, 1], min_speed_mps=0.0)
    reps = [ms.add(_doc(k, u)) for k, u in enumerate(U_WIN)]
    assert reps[0]["message"].startswith(f"no measured margin by {name} (wind from 270 +- 30 deg): ")
    rep, e = reps[-1], _explicit(name)
    assert rep["usable"] and rep["method"] == name and ms.last.method == name
    assert rep["U_cr_mps"] == pytest.approx(e.U_cr, rel=1e-12)
    assert (rep["U_lo_mps"], rep["U_hi_mps"]) == pytest.approx((e.U_lo, e.U_hi), rel=1e-12)
    assert ms.values()["measured_method"] == name and f", {name})" in rep["message"]
    # the prediction 45 m/s lies between the two methods' intervals: each disagrees, the other way round
    assert rep["agree"] == 0.0 and rep["level"] == "WARN"


def test_the_stage_refuses_a_method_that_does_not_fit_its_modes():
    """One critical mode with a ZW method (the margin of a pair) named: refused at construction, naming
    the config key and the method that fits; with ``damping_line_u`` configured, or the default ``auto``,
    it runs."""
    from skewwind_ros.twin.flutter_stage import MeasuredStage

    with pytest.raises(ValueError, match=r"needs 2 critical mode\(s\), 1 given \(methods for 1: "
                                         r"\['damping_line_u'\]\) \(twin.flutter.measured_method; critical "
                                         r"modes \[3\]\)"):
        MeasuredStage(_stage("zw_line_u"), [3])
    assert MeasuredStage(_stage("damping_line_u"), [3]).method == "damping_line_u"
    # the default 'auto': the pair's validated line, one mode's damping line (a config that ran before runs)
    assert MeasuredStage(_stage(None), [3]).method == "damping_line_u"
    assert MeasuredStage(_stage(None), [0, 1]).method == "zw_line_u"
    with pytest.raises(ValueError, match="method must be one of"):
        MeasuredStage(_stage(None), [0, 1], method="quadratic")


def test_the_config_key_default_and_its_typos():
    """The twin's default (the package file and the schema) is the method validated on its aerodynamics; a
    wrong value names the key and the choices, a wrong key the right one."""
    assert load_twin_config().flutter.measured_method == "auto"
    assert twin_config_from_dict({"twin": {}, "wind": {"U": 30.0}}).flutter.measured_method == "auto"
    with pytest.raises(ConfigError, match=r"x.yaml: twin.flutter.measured_method = 'zw_line': must be one of "
                                          r"\['auto', 'zw_line_u', 'zw_quadratic', 'damping_line_u'\] "
                                          r"\(did you mean 'zw_line_u'\?\)"):
        twin_config_from_dict({"twin": {"flutter": {"measured_method": "zw_line"}}, "wind": {"U": 30.0}},
                              "x.yaml")
    with pytest.raises(ConfigError, match=r"twin.flutter.measured_metod = 'zw_line_u': unknown key \(did you "
                                          r"mean 'measured_method'\?\)"):
        twin_config_from_dict({"twin": {"flutter": {"measured_metod": "zw_line_u"}}, "wind": {"U": 30.0}})
    cfg = twin_config_from_dict({"twin": {}, "wind": {"U": 30.0}})
    with pytest.raises(ConfigError, match="twin.flutter.measured_method = 'line'"):
        cfg.replace(flutter=cfg.flutter.__class__(measured_method="line"))


def test_cli_method(tmp_path, capsys):
    """``skewwind flutter measured --method``: the named regression's estimate, named in the output; with a
    regression option of its own refused; ``--U-min-rel`` on its own."""
    from skewwind_ros.cli.flutter import main

    src = tmp_path / "modes.jsonl"
    src.write_text("\n".join(json.dumps(_doc(k, u)) for k, u in enumerate(U_WIN)) + "\n")
    for name in EXPLICIT:
        rc = main(["measured", str(src), "--modes", "0,1", "--method", name, "--png", ""])
        out = capsys.readouterr().out
        assert rc == 0 and f"({name}: zw vs U" in out and f"U_cr = {_explicit(name).U_cr:.1f} m/s" in out
    rc = main(["measured", str(src), "--modes", "0,1", "--degree", "1", "--U-min-rel", "0.3334",
               "--weights", "pooled", "--png", ""])
    out = capsys.readouterr().out
    assert rc == 0 and "(zw vs U, degree 1, 18 windows" in out
    assert f"U_cr = {_explicit('zw_line_u').U_cr:.1f} m/s" in out
    rc = main(["measured", str(src), "--modes", "0,1", "--method", "zw_line_u", "--degree", "2", "--png", ""])
    err = capsys.readouterr().err
    assert rc == 2 and "method 'zw_line_u' sets ['degree'] itself: give one or the other" in err
    rc = main(["measured", str(src), "--modes", "1", "--method", "zw_quadratic", "--png", ""])
    assert rc == 2 and "methods for 1: ['damping_line_u']" in capsys.readouterr().err


def test_skewwind_run_hands_the_method_to_its_nodes(tmp_path):
    """``skewwind run`` writes the effective twin config its nodes read: the configured method survives."""
    from skewwind_ros.cli.run import _write_cfg

    cfg = twin_config_from_dict({"twin": {"flutter": {"measured_method": "zw_quadratic"}},
                                 "wind": {"U": 30.0}})
    _write_cfg(cfg, tmp_path / "eff.yaml")
    assert load_twin_config(tmp_path / "eff.yaml").flutter == cfg.flutter
