"""Twin configuration: YAML (config/twin.yaml) validated on load into :class:`TwinConfig`.

Layout (degrees only here, at the user edge; ``wind:`` is the wind package's storm schema,
:mod:`skewwind_ros.wind.config`)::

    twin:
      bridge: bjornafjorden_curved_5km   # a built-in bridge id or a path to a bridge YAML
      sample_rate_hz: 20.0               # twin step rate [Hz]
      duration_s: 1200.0                 # analysed storm duration after spin-up [s]
      spinup_s: 300.0                    # discarded spin-up [s] (default bridge: first period ~100 s)
      block_size: 20                     # samples per message in lockstep (linear mode)
      n_modes: 100                       # modes kept in the modal model (50 when not given)
      stream_hop_s: 300.0                # turbulence stream segment hop [s] (wind.streaming.WindStream)
      aero:
        mode: linear                     # linear (K_AE/C_AE in the structure) | nonlinear (per-step feedback)
        model: 3d                        # 3d | 2d (2D+1D normal projection, paper sec. 4)
      flutter:
        warn_margin: 1.5                 # margin below this -> WARN
        error_margin: 1.1                # margin below this -> ERROR
        min_speed_mps: 5.0               # below this mean speed the margin is "not applicable"
        window_s: 600.0                  # averaging window of the mean-wind statistics [s]
        measured_method: auto            # regression of the measured margin (flutter.measured_methods)
    wind: {...}                          # storm (see the wind package)

Read by the configkit (:mod:`skewwind_ros.configkit`): bounded YAML loader, the schema is the dataclasses
below (:func:`~skewwind_ros.configkit.build`: file keys, units and bounds in the field metadata). Errors are
one-line :class:`~skewwind_ros.configkit.ConfigError` naming the file, the key and the value; an unknown key
is refused with a did-you-mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from pathlib import Path
from typing import Any

from skewwind_ros.configkit import ConfigError, build, check_keys, load_yaml, option, share_path
from skewwind_ros.flutter.measured_methods import AUTO_METHOD, MARGIN_METHODS

__all__ = ["TwinConfig", "AeroConfig", "FlutterConfig", "load_twin_config", "twin_config_from_dict",
           "default_config_path"]


def default_config_path() -> Path:
    """config/twin.yaml in the package's share folders (:func:`skewwind_ros.configkit.share_dirs`: source
    tree, AMENT_PREFIX_PATH, install prefix)."""
    return share_path("config/twin.yaml")


@dataclass(frozen=True)
class AeroConfig:
    """Aerodynamic load model: ``mode`` in {linear, nonlinear}, ``model`` in {3d, 2d}."""

    mode: str = option("linear", choices=("linear", "nonlinear"))
    model: str = option("3d", choices=("3d", "2d"))


@dataclass(frozen=True)
class FlutterConfig:
    """Flutter-margin thresholds [-], minimum applicable mean speed [m/s], statistics window [s], and the
    named regression of the measured margin (:data:`~skewwind_ros.flutter.measured_methods.MARGIN_METHODS`;
    default ``auto``: ``zw_line_u`` for a pair of critical modes, the one validated on the twin's quasi-steady
    aerodynamics, ``damping_line_u`` for one mode; docs/flutter.md)."""

    warn_margin: float = option(1.5, unit="-")
    error_margin: float = option(1.1, unit="-")
    min_speed_mps: float = option(5.0, unit="m/s", ge=0)
    window_s: float = option(600.0, unit="s", gt=0)
    measured_method: str = option(AUTO_METHOD, choices=(AUTO_METHOD, *MARGIN_METHODS))


@dataclass(frozen=True)
class TwinConfig:
    """Everything the twin needs (SI units); the file keys (``twin:`` section) are in brackets.

    Attributes
    ----------
    bridge : str
        Built-in bridge id or path to a bridge YAML (``bridge``).
    dt : float
        Time step [s] (``sample_rate_hz`` [Hz] in the file: dt = 1 / sample_rate_hz).
    duration : float
        Analysed duration after spin-up [s] (``duration_s``).
    spinup : float
        Discarded spin-up [s] (``spinup_s``).
    seed : int
        Seed of the turbulence (overrides the storm's seed).
    block_size : int
        Samples per lockstep message (linear mode); non-linear mode always uses 1.
    n_modes : int
        Number of modes kept (default 50 when the file does not say).
    stream_hop_s : float
        Turbulence stream segment hop [s].
    wind : dict
        The storm mapping (``wind:`` section), validated by the wind package when the twin is built.
    source : str
        Where the file came from (for messages).
    """

    bridge: str = "bjornafjorden_curved_5km"
    dt: float = option(0.05, name="sample_rate_hz", unit="Hz", gt=0, convert=lambda fs: 1.0 / fs)
    duration: float = option(1200.0, name="duration_s", unit="s", ge=0)
    spinup: float = option(300.0, name="spinup_s", unit="s", ge=0)
    seed: int = option(1, ge=0)
    block_size: int = option(20, ge=1)
    n_modes: int = option(50, ge=1)
    stream_hop_s: float = option(300.0, unit="s", ge=1)
    aero: AeroConfig = field(default_factory=AeroConfig)
    flutter: FlutterConfig = field(default_factory=FlutterConfig)
    wind: dict = option(default_factory=dict, config=False)
    source: str = option("<defaults>", config=False)

    @property
    def dt_ns(self) -> int:
        """Time step [ns] (integer, so stamps are exact)."""
        return int(round(self.dt * 1e9))

    @property
    def n_spinup(self) -> int:
        """Spin-up steps."""
        return int(round(self.spinup / self.dt))

    @property
    def n_steps(self) -> int:
        """Total steps (spin-up + analysed)."""
        return self.n_spinup + int(round(self.duration / self.dt))

    def replace(self, **kw: Any) -> TwinConfig:
        """A copy with fields changed (``aero_mode=`` / ``aero_model=`` change the nested aero config)."""
        aero = self.aero
        if "aero_mode" in kw:
            aero = replace(aero, mode=kw.pop("aero_mode"))
        if "aero_model" in kw:
            aero = replace(aero, model=kw.pop("aero_model"))
        out = replace(self, aero=aero, **kw)
        _validate(out, out.source)
        return out


def _validate(c: TwinConfig, src: str) -> None:
    """The rules between fields (the per-field ones are in the :func:`option` metadata)."""
    def bad(key: str, val: Any, why: str) -> ConfigError:
        return ConfigError(src, f"twin.{key}", val, why)

    for key, val in (("dt", c.dt), ("duration_s", c.duration), ("spinup_s", c.spinup)):
        if not isinstance(val, (int, float)) or not math.isfinite(val) or val < 0:
            raise bad(key, val, "must be a finite non-negative number")
    if c.dt <= 0:
        raise bad("sample_rate_hz", 1 / c.dt if c.dt else c.dt, "must be > 0")
    if abs(c.dt_ns * 1e-9 - c.dt) > 1e-12:
        raise bad("sample_rate_hz", 1 / c.dt, "must give a whole number of nanoseconds per step")
    if not isinstance(c.block_size, int) or c.block_size < 1:
        raise bad("block_size", c.block_size, "must be an integer >= 1")
    hop = c.stream_hop_s
    if not (isinstance(hop, (int, float)) and math.isfinite(hop) and hop >= 1):
        raise bad("stream_hop_s", c.stream_hop_s, "must be a number >= 1 s")
    if not isinstance(c.n_modes, int) or c.n_modes < 1:
        raise bad("n_modes", c.n_modes, "must be an integer >= 1")
    if c.aero.mode not in ("linear", "nonlinear"):
        raise bad("aero.mode", c.aero.mode, "must be 'linear' or 'nonlinear'")
    if c.aero.model not in ("3d", "2d"):
        raise bad("aero.model", c.aero.model, "must be '3d' or '2d'")
    f = c.flutter
    if not (0 < f.error_margin <= f.warn_margin):
        raise bad("flutter.error_margin", f.error_margin, f"must satisfy 0 < error_margin <= warn_margin "
                  f"({f.warn_margin})")
    if f.min_speed_mps < 0 or f.window_s <= 0:
        raise bad("flutter", {"min_speed_mps": f.min_speed_mps, "window_s": f.window_s}, "must be >= 0 / > 0")
    if f.measured_method != AUTO_METHOD and f.measured_method not in MARGIN_METHODS:
        raise bad("flutter.measured_method", f.measured_method,
                  f"must be one of {[AUTO_METHOD, *MARGIN_METHODS]}")
    if not isinstance(c.seed, int) or c.seed < 0:
        raise bad("seed", c.seed, "must be a non-negative integer")


def twin_config_from_dict(raw: Any, source: str = "<dict>") -> TwinConfig:
    """Validate the twin YAML mapping (see module docstring); unknown keys are refused with a
    did-you-mean."""
    if not isinstance(raw, dict):
        raise ConfigError(source, "", raw, "top level must be a mapping with keys 'twin' and 'wind'")
    check_keys(raw, ("twin", "wind"), source)
    wind = raw.get("wind") or {}
    if not isinstance(wind, dict):
        raise ConfigError(source, "wind", wind, "must be a mapping")
    c = build(TwinConfig, raw.get("twin"), source, "twin", wind=dict(wind), source=source)
    _validate(c, source)
    return c


def load_twin_config(path: str | Path | None = None) -> TwinConfig:
    """Load a twin YAML (default: the package's config/twin.yaml), within the kit's YAML budgets."""
    p = Path(path) if path else default_config_path()
    return twin_config_from_dict(load_yaml(p, what="twin config"), str(p))
