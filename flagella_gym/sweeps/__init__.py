"""Parameter sweeps: a grid spec (:mod:`.spec`), an on-disk store that survives being killed
(:mod:`.store`), one run's work (:mod:`.runner`) and the Dask driver (:mod:`.dask_driver`)."""

from .dask_driver import run_sweep
from .spec import Run, SweepSpec, load_spec
from .store import SweepStore

__all__ = ["Run", "SweepSpec", "SweepStore", "load_spec", "run_sweep"]
