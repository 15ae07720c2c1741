"""flagella-gym: swimming sperm and cilia from first principles, as Gymnasium environments.

Physics (``flagella_gym.physics``), time stepping (``flagella_gym.numerics``), simulation
drivers and results (``flagella_gym.simulation``), analysis (``flagella_gym.analysis``).
"""

from .parameters import MotorParams, SwimmerParams, preset

__version__ = "0.1.0"
__all__ = ["MotorParams", "SwimmerParams", "preset", "__version__"]
