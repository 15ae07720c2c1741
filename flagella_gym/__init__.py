"""flagella-gym: swimming sperm and cilia from first principles, as Gymnasium environments.

Physics (``flagella_gym.physics``), time stepping (``flagella_gym.numerics``), simulation
drivers and results (``flagella_gym.simulation``), analysis and fitting
(``flagella_gym.analysis``), environments (``flagella_gym.envs``), rerun recordings
(``flagella_gym.recording``), controllers and RL agents (``flagella_gym.agents``), parameter
sweeps on Dask (``flagella_gym.sweeps``), the command line (``flagella_gym.cli``).
"""

from . import _moved, _numba_cache

_numba_cache.configure()  # before any compiled function is defined (see the module)
_moved.install()          # modules that moved stay importable under their old paths

from gymnasium.envs.registration import register as _register  # noqa: E402

from .parameters import MotorParams, SwimmerParams, preset  # noqa: E402

__version__ = "0.1.0"

_register(id="flagella_gym/Swim-v0", entry_point="flagella_gym.envs.swim:SwimEnv",
          vector_entry_point="flagella_gym.envs.batched:swim_vector_env")
_register(id="flagella_gym/Chemotaxis-v0", entry_point="flagella_gym.envs.chemotaxis:ChemotaxisEnv",
          vector_entry_point="flagella_gym.envs.batched:chemotaxis_vector_env")
__all__ = ["MotorParams", "SwimmerParams", "preset", "__version__"]
