"""Running a model in time: the driver (:class:`Simulation`, :func:`simulate`), its options
(:class:`SolverOptions`), many simulations advanced in one compiled call (:mod:`.batch`), the
ramped parameter switch (:mod:`.control_ramp`), the result layout (:mod:`.results`) and the
cached limit-cycle states episodes start from (:mod:`.limit_cycle`).
"""

from .driver import (INTEGRATORS, Simulation, Snapshot, output_times, rd_solver, simulate,
                     simulate_rd)
from .options import SolverOptions

__all__ = ["SolverOptions", "Simulation", "Snapshot", "simulate", "simulate_rd", "rd_solver",
           "output_times", "INTEGRATORS"]
