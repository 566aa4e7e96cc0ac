"""skewwind_ros.structure: bridge models, modal analysis, time integration, frequency-domain response.

Public interface (see docs/structure.md):

- :func:`load_bridge` -> :class:`Bridge` (geometry, frames, sections, sensors)
- :func:`modal_model` -> :class:`ModalModel` (frequencies, mass-normalised modes, classification)
- :func:`modal_aero_matrices`, :func:`modal_forces`, :func:`nodal_loads` (load and K_AE/C_AE spreading)
- :class:`ModalIntegrator` (exact / Newmark, streaming ``step`` and ``run``)
- :func:`buffeting_response_fd` (eqs. 136-141); :class:`SeparationSpectra` (co-spectra by separation class:
  eq. 139 as an exact sum over the girder's distinct separations)
- :func:`static_response`, :func:`mean_wind_response`, :func:`dead_load`
- :class:`SensorSet` (outputs at sensors)
"""

from skewwind_ros.structure.aeroelastic import (
    global_aero_matrix,
    modal_aero_matrices,
    modal_buffeting_matrix,
    modal_forces,
    nodal_loads,
)
from skewwind_ros.structure.bridge import DEFAULT_BRIDGE, Bridge, Sensor, builtin_bridges, load_bridge
from skewwind_ros.structure.config import ConfigError, load_config
from skewwind_ros.structure.frequency import FDResult, buffeting_response_fd, davenport_peak_factor
from skewwind_ros.structure.integrate import ModalIntegrator, ModalState, nodal_response
from skewwind_ros.structure.modal import ModalModel, modal_model
from skewwind_ros.structure.sensors import SensorSet
from skewwind_ros.structure.separation import SeparationSpectra
from skewwind_ros.structure.static import dead_load, mean_wind_response, static_response

__all__ = [
    "DEFAULT_BRIDGE", "Bridge", "ConfigError", "FDResult", "ModalIntegrator", "ModalModel", "ModalState",
    "SeparationSpectra", "Sensor", "SensorSet", "buffeting_response_fd", "builtin_bridges",
    "davenport_peak_factor", "dead_load",
    "global_aero_matrix", "load_bridge", "load_config", "mean_wind_response", "modal_aero_matrices",
    "modal_buffeting_matrix", "modal_forces", "modal_model", "nodal_loads", "nodal_response",
    "static_response",
]
