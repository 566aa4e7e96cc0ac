"""Study configuration: the cases of a design / long-term study from a YAML grid or a CSV of storm events.

A study file (``config/studies/*.yaml``) has these sections; every key is checked by the configkit (unknown
keys with a did-you-mean, types, bounds; units in the key names and below)::

    study:                      # how every case is computed
      name: demo                # label (provenance only)
      seed: 1                   # study seed; each case's seed = hash(study seed, case key), never task order
      n_modes: 20               # modes of the modal model (FE bridges; all modes for section/imported models)
      duration_s: 600.0         # short-term period T [s] of the peak factors and the long-term statistics
      points_per_peak: 2.0      # density of the converged frequency grid (structure/grid.py)
      flutter: true             # per direction and approach the flutter U_cr (flutter/bridge.py)
      flutter_U_max_mps: 150.0  # highest speed searched for U_cr [m/s]
      td_duration_s: 600.0      # TD cases (grid domain td): analysed duration of the twin run [s]
      td_spinup_s: 200.0        # TD: discarded spin-up [s]
      td_sample_rate_hz: 10.0   # TD: twin step rate [Hz] (the wind refuses one losing > 15 % of a variance)
      td_aero: linear           # TD: linear (K_AE/C_AE in the structure) | nonlinear (per-step feedback)
    grid:                       # the case grid: the Cartesian product of these lists
      bridge: [bjornafjorden_curved_5km]   # bridge ids / files (variants)
      U_mps: [20.0, 30.0]       # mean speed at deck height [m/s]
      direction_deg: [0.0, 30.0]  # global mean-wind yaw beta_G [deg] (eq. 10: 0 = wind along +Y_Gs, normal
                                #   to the chord of the default bridge)
      I_u: [0.10]               # along-wind turbulence intensity sigma_u / U [-]
      approach: [3d, 2d]        # 3d: skew-wind theory (eqs. 51, 59-64); 2d: 2D+1D normal projection (sec. 4)
      domain: [fd]              # fd: frequency domain (studies/model.py); td: a time-domain run of the
                                #   in-process twin (twin/pipeline.py) of the same case as well
      aero: [linear, nonlinear] # optional, TD cases only: the twin's self-excited and buffeting forces
                                #   linear (K_AE/C_AE) or non-linear (per-step feedback), an axis of the TD
                                #   cases (without it study.td_aero applies to all). FD is linear by
                                #   definition: with domain fd only [linear] is accepted
    events: storms.csv          # optional instead of grid U/direction/I_u: one case per row, columns U_mps,
                                #   direction_deg, I_u (bridge and approach still from grid)
    turbulence:                 # spectra and coherence shared by all cases
      ratio_vw: [0.75, 0.5]     # sigma_v / sigma_u, sigma_w / sigma_u [-]
      length_scale_m: [150.0, 50.0, 15.0]  # Kaimal length scales of u, v, w [m] (wind/spectra.py)
      coherence_decay: [10.0, 6.5, 3.0]    # Davenport decay C_u, C_v, C_w [-]: exp(-C f d / U)
    climate: ...                # the wind climate of the long-term statistics (studies/longterm.py)
    longterm: ...

Only ``study``, ``grid``, ``events`` and ``turbulence`` define the cases: their canonical JSON (and the
events file's bytes) is the **config hash** a store is tied to; ``climate`` and ``longterm`` may change
without invalidating the stored cases. The ``td_*`` settings and ``grid.domain`` enter the hash only when
the grid asks for TD cases (a study without them keeps the hash, and the store, it had before they existed);
``grid.aero`` enters it (and a TD case's parameters, hence its key) only when the file gives it.
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass, field, replace
import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any

from skewwind_ros.configkit import ConfigError, build, check_keys, load_yaml, option
from skewwind_ros.studies.longterm import Climate, LongTermSettings, climate_from_mapping

__all__ = ["StudySettings", "GridSettings", "Turbulence", "Case", "StudySpec", "load_study",
           "study_from_mapping", "case_seed"]

APPROACHES = ("3d", "2d")
DOMAINS = ("fd", "td")
AEROS = ("linear", "nonlinear")
TD_KEYS = ("td_duration_s", "td_spinup_s", "td_sample_rate_hz", "td_aero")


@dataclass(frozen=True)
class StudySettings:
    """``study:`` how every case is computed (see the module docstring for units)."""

    name: str = "study"
    seed: int = option(0, ge=0)
    n_modes: int = option(20, ge=1, le=400)
    duration_s: float = option(600.0, gt=0.0, le=86400.0, unit="s")
    points_per_peak: float = option(2.0, gt=0.0, le=64.0)
    flutter: bool = True
    flutter_U_max_mps: float = option(150.0, gt=1.0, le=1000.0, unit="m/s")
    td_duration_s: float = option(600.0, gt=0.0, le=86400.0, unit="s")
    td_spinup_s: float = option(200.0, ge=0.0, le=86400.0, unit="s")
    td_sample_rate_hz: float = option(10.0, gt=0.0, le=200.0, unit="Hz")
    td_aero: str = option("linear", choices=("linear", "nonlinear"))


@dataclass(frozen=True)
class GridSettings:
    """``grid:`` the axes of the case grid (their Cartesian product)."""

    bridge: tuple[str, ...] = ("bjornafjorden_curved_5km",)
    U_mps: tuple[float, ...] = option((30.0,), gt=0.0, le=150.0, unit="m/s")
    direction_deg: tuple[float, ...] = option((0.0,), ge=-360.0, le=360.0, unit="deg")
    I_u: tuple[float, ...] = option((0.10,), gt=0.0, le=1.0)
    approach: tuple[str, ...] = option(("3d",), check=lambda a: None if a in APPROACHES else
                                       f"must be one of {list(APPROACHES)}")
    domain: tuple[str, ...] = option(("fd",), check=lambda a: None if a in DOMAINS else
                                     f"must be one of {list(DOMAINS)}")
    aero: tuple[str, ...] = option(("linear",), check=lambda a: None if a in AEROS else
                                   f"must be one of {list(AEROS)}")


@dataclass(frozen=True)
class Turbulence:
    """``turbulence:`` spectra and coherence shared by every case."""

    ratio_vw: tuple[float, float] = option((0.75, 0.5), gt=0.0, le=2.0)
    length_scale_m: tuple[float, float, float] = option((150.0, 50.0, 15.0), gt=0.0, le=1e4, unit="m")
    coherence_decay: tuple[float, float, float] = option((10.0, 6.5, 3.0), ge=0.0, le=100.0)


@dataclass(frozen=True)
class Case:
    """One case: bridge, approach, mean speed U [m/s], direction beta_G [deg], intensity I_u [-], domain
    (fd / td), and for a TD case of a grid with an ``aero`` axis its aero (linear / nonlinear; None:
    ``study.td_aero``); ``key`` is a hash of these (the store's key), ``seed`` derived from the study seed
    and the key. An FD case's parameters (and key) do not name the domain (as before TD cases existed)."""

    bridge: str
    approach: str
    U_mps: float
    direction_deg: float
    I_u: float
    key: str = ""
    seed: int = 0
    domain: str = "fd"
    aero: str | None = None

    def params(self) -> dict:
        p = {"bridge": self.bridge, "approach": self.approach, "U_mps": float(self.U_mps),
             "direction_deg": float(self.direction_deg), "I_u": float(self.I_u)}
        if self.domain != "fd":
            p["domain"] = self.domain
        if self.aero is not None:
            p["aero"] = self.aero
        return p


@dataclass(frozen=True)
class FlutterTask:
    """U_cr of one bridge, approach and direction [deg]."""

    bridge: str
    approach: str
    direction_deg: float
    key: str = ""


@dataclass(frozen=True)
class StudySpec:
    """A validated study: settings, the cases, the flutter tasks, the config hash (see module docstring)."""

    settings: StudySettings
    grid: GridSettings
    turbulence: Turbulence
    cases: tuple[Case, ...]
    flutter: tuple[FlutterTask, ...]
    config_hash: str
    source: str = "<dict>"
    climate: Climate | None = None
    longterm: LongTermSettings = field(default_factory=LongTermSettings)

    def payload(self) -> dict:
        """What a worker needs to compute any case (small; sent to each worker once)."""
        return {"settings": asdict(self.settings), "turbulence": asdict(self.turbulence),
                "config_hash": self.config_hash}


def _key(kind: str, params: dict) -> str:
    text = json.dumps({"kind": kind, **params}, sort_keys=True, separators=(",", ":"))
    pre = "td" if params.get("domain") == "td" else ""
    return f"{pre}{params.get('approach', 'x')}-" + hashlib.sha256(text.encode()).hexdigest()[:16]


def case_seed(study_seed: int, key: str) -> int:
    """The case's seed: the first 8 bytes of sha256(study seed, key) (independent of the task order)."""
    return int.from_bytes(hashlib.sha256(f"{int(study_seed)}:{key}".encode()).digest()[:8], "little") >> 1


def _norm_dir(d: float) -> float:
    """Direction in [0, 360) deg (a grid may say -30 or 390)."""
    x = math.fmod(float(d), 360.0)
    return x + 360.0 if x < 0 else (0.0 if x == 360.0 else x)


def _events(path: Path, file: str) -> list[tuple[float, float, float]]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(file, "events", str(path), f"cannot read the events CSV ({exc.strerror})") from None
    rows = list(csv.DictReader(text.splitlines()))
    need = ("U_mps", "direction_deg", "I_u")
    if not rows:
        raise ConfigError(str(path), "", why="no storm events (an empty CSV)")
    missing = [c for c in need if c not in rows[0]]
    if missing:
        raise ConfigError(str(path), "", why=f"missing column(s) {missing}; expected {list(need)}")
    out = []
    for i, r in enumerate(rows):
        try:
            U, d, I = (float(r[c]) for c in need)
        except (TypeError, ValueError):
            raise ConfigError(str(path), f"row {i + 2}", r,
                              "U_mps, direction_deg, I_u must be numbers") from None
        if not (0 < U <= 150 and math.isfinite(d) and 0 < I <= 1):
            raise ConfigError(str(path), f"row {i + 2}", r, "needs 0 < U_mps <= 150, finite direction_deg, "
                              "0 < I_u <= 1")
        out.append((U, d, I))
    return out


def study_from_mapping(data: Any, file: str = "<dict>", base_dir: Path | None = None) -> StudySpec:
    """A :class:`StudySpec` from the parsed YAML mapping (module docstring); ConfigError if refused."""
    if not isinstance(data, dict):
        raise ConfigError(file, "<root>", data, "a study file must be a mapping")
    check_keys(data, ("study", "grid", "events", "turbulence", "climate", "longterm"), file)
    st = build(StudySettings, data.get("study"), file, "study")
    gr = build(GridSettings, data.get("grid"), file, "grid")
    tu = build(Turbulence, data.get("turbulence"), file, "turbulence")
    td = "td" in gr.domain
    if not gr.domain:
        raise ConfigError(file, "grid.domain", [], "needs fd, td or both")
    aero_axis = isinstance(data.get("grid"), dict) and "aero" in data["grid"]
    _check_aero(gr, st, aero_axis, data, file)
    h = hashlib.sha256()
    keep = {k: v for k, v in asdict(st).items() if k != "name" and (td or k not in TD_KEYS)}
    h.update(json.dumps({"study": keep,
                         "grid": {k: v for k, v in asdict(gr).items()
                                  if (td or k != "domain") and (aero_axis or k != "aero")},
                         "turbulence": asdict(tu)}, sort_keys=True).encode())
    if data.get("events") is not None:
        if not isinstance(data["events"], str):
            raise ConfigError(file, "events", data["events"], "must be the path of a CSV file")
        p = Path(data["events"])
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
        ev = _events(p, file)
        h.update(p.read_bytes())
        triples = ev
    else:
        triples = list(itertools.product(gr.U_mps, gr.direction_deg, gr.I_u))
    if not triples or not gr.bridge or not gr.approach:
        raise ConfigError(file, "grid", why="the study has no cases (an empty axis)")
    seen: dict[str, Case] = {}
    variants = [("fd", None)] if "fd" in gr.domain else []
    if td:
        variants += [("td", a) for a in gr.aero] if aero_axis else [("td", None)]
    for (dom, aero), br, ap, (U, d, I) in itertools.product(variants, gr.bridge, gr.approach, triples):
        c = Case(bridge=br, approach=ap, U_mps=float(U), direction_deg=_norm_dir(d), I_u=float(I), domain=dom,
                 aero=aero)
        k = _key("case", c.params())
        seen.setdefault(k, replace(c, key=k, seed=case_seed(st.seed, k)))
    cases = tuple(seen.values())
    fl = []
    if st.flutter:
        dirs = sorted({c.direction_deg for c in cases})
        for br, ap, d in itertools.product(gr.bridge, gr.approach, dirs):
            p = {"bridge": br, "approach": ap, "direction_deg": d}
            fl.append(FlutterTask(**p, key="flutter-" + _key("flutter", p)))
    climate = climate_from_mapping(data.get("climate"), file) if data.get("climate") is not None else None
    lt = build(LongTermSettings, data.get("longterm"), file, "longterm")
    if climate is not None:
        # a direction outside the climate, or a sector without a direction: refused up front
        climate.direction_weights(sorted({c.direction_deg for c in cases}), file)
    return StudySpec(settings=st, grid=gr, turbulence=tu, cases=cases, flutter=tuple(fl),
                     config_hash=h.hexdigest()[:20], source=file, climate=climate, longterm=lt)


def _check_aero(gr: GridSettings, st: StudySettings, aero_axis: bool, data: dict, file: str) -> None:
    """``grid.aero`` (module docstring): TD cases only, not beside ``study.td_aero``; non-linear TD cases
    of the 3D approach only (the twin's non-linear loads, twin/load_stage.py)."""
    nonlin = "nonlinear" in gr.aero if aero_axis else st.td_aero == "nonlinear"
    if "td" in gr.domain and nonlin and "2d" in gr.approach:
        raise ConfigError(file, "grid.approach", list(gr.approach), "non-linear TD cases are 3D only (the "
                          "twin's non-linear time-domain loads are wired for the 3D approach): approach [3d] "
                          "or linear aero")
    if not aero_axis:
        return
    if not gr.aero:
        raise ConfigError(file, "grid.aero", [], "needs linear, nonlinear or both (or leave it out)")
    if "nonlinear" in gr.aero and "fd" in gr.domain:
        raise ConfigError(file, "grid.aero", list(gr.aero),
                          "a non-linear FD case: the frequency-domain response is linear by definition (a "
                          "linear transfer of the turbulence spectra with the linearised K_AE, C_AE, eqs. "
                          "136-141); non-linear aero needs TD cases: grid.domain: [td]")
    if "fd" in gr.domain and "td" not in gr.domain:
        return
    if isinstance(data.get("study"), dict) and "td_aero" in data["study"]:
        raise ConfigError(file, "study.td_aero", st.td_aero, "give the TD aero in one place: grid.aero is "
                          "an axis of the TD cases, study.td_aero the one value of all of them")


def load_study(path: str | Path) -> StudySpec:
    """Read and validate a study YAML file (ConfigError / FileNotFoundError on bad input)."""
    p = Path(path)
    data = load_yaml(p, what="study file")
    return study_from_mapping(data, str(p), p.parent)
