"""The phase-reduced swimmer: the bottom rung of the fidelity ladder phase → decoupled → chemoEH.

:mod:`.tables` -- limit-cycle tables over phase and the control grid (build, load, check);
:mod:`.swimmer` -- the vectorised phase model of N swimmers (:class:`PhaseSwimmers`);
:mod:`.fidelity` -- its measured error against the decoupled (and chemoEH) model.
"""

from .swimmer import PhaseSwimmers
from .tables import (
                     PhaseTables,
                     StaleTableError,
                     TableSpec,
                     build_tables,
                     covers,
                     default_spec,
                     default_tables,
                     load_tables,
                     tables_for,
)

__all__ = ["PhaseSwimmers", "PhaseTables", "StaleTableError", "TableSpec", "build_tables",
           "covers", "default_spec", "default_tables", "load_tables", "tables_for"]
