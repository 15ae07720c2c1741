"""The surrogate rung as a vector env: N learned surrogate swimmers stepped as arrays.

``gym.make_vec("flagella_gym/Chemotaxis-v0", num_envs=N, model="surrogate")`` returns a
:class:`SurrogateVectorEnv`: the phase rung's array env (:mod:`.phase_vector`: ``SyncVectorEnv``
over N single envs, same spaces, seeds, autoreset modes, info layout and numbers bit for bit)
over :class:`~flagella_gym.surrogate.swimmers.SurrogateSwimmers`.
"""

from __future__ import annotations

import numpy as np

from ..rungs import START_PHASES, get_rung
from ..surrogate.swimmers import SurrogateSwimmers
from .phase_vector import PhaseVectorEnv

__all__ = ["SurrogateVectorEnv"]


class SurrogateVectorEnv(PhaseVectorEnv):
    """N surrogate swimmers of one env id, stepped as arrays (see :class:`PhaseVectorEnv`;
    ``model`` must be ``"surrogate"``)."""

    model = "surrogate"
    statistics_key = "surrogate_steps"

    def _arrays(self, template, num_envs: int, parallel: bool):
        weights = get_rung("surrogate").weights(template.base_params, template.options,
                                                template._spans())
        # a start is the base cycle's cached snapshot k itself
        return SurrogateSwimmers(weights, num_envs, parallel=parallel), np.arange(START_PHASES)
