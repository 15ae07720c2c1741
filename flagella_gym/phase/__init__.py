"""The phase-reduced swimmer: the model behind the fast rung of the ladder phase → decoupled →
chemoEH (its env rung is :mod:`flagella_gym.rungs.phase`).

A phase table samples the limit cycles of the mechanistic swimmer over phase × a control grid:

* :mod:`.table_spec` -- what a table is built from (:class:`TableSpec`, its key) and its grid;
* :mod:`.sampling` -- one grid point: a cycle sampled over one period;
* :mod:`.isochrons` -- the phase offsets that make the table's phase the beat's asymptotic one;
* :mod:`.assembly` -- the points aligned, combined and stacked into a :class:`PhaseTables`;
* :mod:`.table` -- the assembled table and its file (save, :func:`load_tables`);
* :mod:`.build` -- the resumable Dask build (:func:`build_tables`);
* :mod:`.cache` -- the table for a spec: shipped, cached or built (:func:`tables_for`);
* :mod:`.field_codec` -- the fields' 16-bit storage.

On the tables: :mod:`.swimmer` (:class:`PhaseSwimmers`, N swimmers stepped as arrays),
:mod:`.fidelity_cases` (the cases its error is measured on, run by ``flagella-gym bench
fidelity``), :mod:`.floquet` (how long the mechanistic beat remembers a perturbation).
"""

from .assembly import assemble
from .build import build_tables, cache_path
from .cache import DATA_DIR, DEFAULT_TABLE, SHIPPED_TABLES, covers, default_tables, tables_for
from .sampling import build_point
from .table_spec import (FORMAT, REFERENCE, StaleTableError, TableSpec, default_spec,
                         viscosity_spec)
from .swimmer import PhaseSwimmers
from .table import PhaseTables, load_tables

__all__ = ["PhaseSwimmers", "PhaseTables", "StaleTableError", "TableSpec", "assemble",
           "build_point", "build_tables",
           "cache_path", "covers", "default_spec", "default_tables", "load_tables",
           "tables_for", "viscosity_spec", "DATA_DIR", "DEFAULT_TABLE", "SHIPPED_TABLES",
           "FORMAT", "REFERENCE"]
