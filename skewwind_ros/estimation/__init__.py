"""State estimation on the modal model: Kalman filter, RTS smoother, virtual sensors (ROS-free).

* :mod:`~skewwind_ros.estimation.loads`: modal load models (the process noise) from the twin's buffeting
  spectra, flat, or unknown inputs (augmented random-walk loads);
* :mod:`~skewwind_ros.estimation.model`: the state-space model ``[q, q', p]`` at one mean wind, measurement
  rows of accelerometers, GNSS/displacement and strain, the detectability test;
* :mod:`~skewwind_ros.estimation.kalman`: steady-state gains (Riccati), filter, smoother, the time-varying
  baseline, the load-intensity fit;
* :mod:`~skewwind_ros.estimation.scores`: leave-one-out scores (NRMSE, correlation, coverage).

docs/estimation.md has the method, the limits and the measured results.
"""

from skewwind_ros.estimation.kalman import (
                                            CovarianceFilter,
                                            FilterResult,
                                            SteadyStateFilter,
                                            SteadyStateGain,
                                            fit_load_scale,
                                            nis_band,
                                            steady_state_gain,
)
from skewwind_ros.estimation.loads import (
                                            LoadModel,
                                            buffeting_load_model,
                                            flat_load_model,
                                            modal_load_spectra,
                                            unknown_input_load_model,
)
from skewwind_ros.estimation.model import (
                                            Channel,
                                            DetectabilityError,
                                            EstimatorModel,
                                            check_detectability,
                                            make_sensor,
                                            strain_rows,
)
from skewwind_ros.estimation.scores import score_channels

__all__ = ["CovarianceFilter", "FilterResult", "SteadyStateFilter", "SteadyStateGain", "fit_load_scale",
           "nis_band", "steady_state_gain", "LoadModel", "buffeting_load_model", "flat_load_model",
           "modal_load_spectra", "unknown_input_load_model", "Channel", "DetectabilityError",
           "EstimatorModel",
           "check_detectability", "make_sensor", "strain_rows", "score_channels"]
