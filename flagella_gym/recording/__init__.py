"""rerun recordings of env episodes (:class:`RecordEpisode`) and of simulation results
(:func:`record_result`); entity paths and the default blueprint in :mod:`.layout`."""

from .episode import RecordEpisode
from .layout import episode_blueprint, result_blueprint
from .result import record_result

__all__ = ["RecordEpisode", "record_result", "episode_blueprint", "result_blueprint"]
