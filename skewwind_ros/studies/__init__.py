"""Design and long-term studies: many FD buffeting cases (speed x direction x turbulence x bridge x 3D/2D+1D)
and per-direction flutter speeds, run serially or on Dask, in a resumable store; long-term statistics.

ROS-free (numpy/scipy/PyYAML; Dask only when a cluster is asked for). Python API::

    from skewwind_ros.studies import load_study, Store, run_study, study_report
    spec = load_study("config/studies/demo.yaml")
    store = Store.open("demo.store", spec)
    run_study(spec, store)                 # embedded 2-worker LocalCluster; serial=True for none
    print(study_report(spec, store))

See docs/studies.md.
"""

from skewwind_ros.studies.config import Case, StudySpec, load_study, study_from_mapping
from skewwind_ros.studies.engine import RunSummary, SchedulerUnreachableError, run_study
from skewwind_ros.studies.report import study_report, study_tables
from skewwind_ros.studies.store import Store, StoreMismatchError

__all__ = ["Case", "StudySpec", "load_study", "study_from_mapping", "Store", "StoreMismatchError",
           "run_study",            "RunSummary", "SchedulerUnreachableError", "study_report", "study_tables"]
