"""rerun recordings of env episodes (:class:`RecordEpisode`) and of simulation results
(:func:`record_result`), chosen swimmers of vector envs (:class:`VectorRecorder`); entity paths and the default blueprint in :mod:`.layout`."""

from .episode import RecordEpisode
from .layout import episode_blueprint, result_blueprint
from .simulation_result import record_result
from .vector import VectorRecorder

__all__ = ["RecordEpisode", "VectorRecorder", "record_result", "episode_blueprint",
           "result_blueprint"]
