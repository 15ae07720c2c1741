"""flagella-gym: swimming sperm and cilia from first principles, as Gymnasium environments.

Physics (``flagella_gym.physics``), time stepping (``flagella_gym.numerics``), simulation
drivers and results (``flagella_gym.simulation``), analysis (``flagella_gym.analysis``).
"""

from gymnasium.envs.registration import register as _register

from .parameters import MotorParams, SwimmerParams, preset

__version__ = "0.1.0"

_register(id="flagella_gym/Swim-v0", entry_point="flagella_gym.envs.swim:SwimEnv")
_register(id="flagella_gym/Chemotaxis-v0", entry_point="flagella_gym.envs.chemotaxis:ChemotaxisEnv")
__all__ = ["MotorParams", "SwimmerParams", "preset", "__version__"]
