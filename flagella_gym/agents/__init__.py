"""Controllers and RL agents for the swimmer envs: scripted baselines (``controllers``),
SB3 training (``training``) and evaluation (``evaluation``)."""

from .controllers import (ConstantController, CurvatureChemotaxisController, CurvatureGains,
                          RandomController)

__all__ = ["ConstantController", "CurvatureChemotaxisController", "CurvatureGains",
           "RandomController"]
