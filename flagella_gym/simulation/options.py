"""How a simulation is discretised and integrated: :class:`SolverOptions`, declared once
(validation, the command line's flags and docs/parameters.md come from the declarations)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..numerics.bdf import STIFF_KH
from ..parameters import MotorParams, SwimmerParams, documentation, parameter, validate

__all__ = ["SolverOptions", "parameter_documentation", "REGENERATE_DOCS"]


@dataclass(frozen=True)
class SolverOptions:
    """Discretisation and tolerances; each field's meaning and valid values are declared with
    it (:func:`~flagella_gym.parameters.parameter_table`).

    The motors' tolerance: tighter values than the default cost steps without changing the
    limit cycle (measured at the bull-sperm set: R² > 0.999999 against rtol 1e-9 references).
    The algebraic unknowns are excluded from the error test, so ``atol_forces`` only sets how
    tightly Newton converges them.
    """

    points: int = parameter(101, "arclength nodes m (the paper uses 101)", low=5)
    rtol: float = parameter(1e-6, "relative tolerance", low=0.0, high=0.1, low_open=True,
                            high_open=True)
    atol_shape: float = parameter(1e-8, "absolute tolerance on the angles γ, θ", unit="rad",
                                  low=0.0, low_open=True)
    atol_motors: float = parameter(1e-6, "absolute tolerance on the bound fractions n± "
                                   "(which range over ~1e-3 … 0.5)", low=0.0, low_open=True)
    atol_forces: float = parameter(1e-6, "absolute tolerance (Newton's) on the algebraic "
                                   "unknowns: internal forces N, T and chemoEH's auxiliaries",
                                   low=0.0, low_open=True)
    max_steps: int = parameter(200_000, "internal steps allowed between two outputs", low=1)
    integrator: str = parameter("bdf", "compiled variable-order BDF (hands the rare "
                                "sub-resolution transients to IDA) or SUNDIALS IDA throughout",
                                choices=("bdf", "ida"))
    stiff_decay: float = parameter(STIFF_KH, "BDF only: a bound fraction whose relaxation "
                                   "rate K has K·h above this leaves the error test (stiff "
                                   "decay: runaway detachment passed, not resolved); 0 = off",
                                   low=0.0)

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes) -> "SolverOptions":
        return replace(self, **changes)


#: The command that writes docs/parameters.md (a test checks the page is current).
REGENERATE_DOCS = "flagella-gym parameters > docs/parameters.md"


def parameter_documentation() -> str:
    """docs/parameters.md: every declared parameter of the models and the solver."""
    return documentation((MotorParams, SwimmerParams, SolverOptions), REGENERATE_DOCS)
