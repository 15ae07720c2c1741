"""Finding the phase table for a spec: a shipped table, a cached build, or a build on
demand; each file is read once per process and shared (:func:`tables_for`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .build import build_tables, cache_path
from .table_spec import SHIPPED_SPECS, StaleTableError, TableSpec, default_spec
from .table import PhaseTables, load_tables, rebuild_hint

__all__ = ["DATA_DIR", "DEFAULT_TABLE", "SHIPPED_TABLES", "cache_path", "covers",
           "default_tables", "tables_for"]

DATA_DIR = Path(__file__).parent / "data"
#: the shipped table (bull sperm, the env's default spans; :func:`~.table_spec.default_spec`)
DEFAULT_TABLE = DATA_DIR / "bull-sperm.npz"
#: every shipped table by name (:data:`~.table_spec.SHIPPED_SPECS`): the default one and the
#: chemoEH viscosity table (:func:`~.table_spec.viscosity_spec`)
SHIPPED_TABLES = {name: DATA_DIR / f"{name}.npz" for name in SHIPPED_SPECS}


#: tables already read by default_tables/tables_for, by (path, modification time): one object
#: per file, so every model on it shares the derived lookup arrays (phase.swimmer)
_LOADED: dict[tuple[str, float], PhaseTables] = {}


def _load_shared(path: Path, spec: TableSpec | None = None) -> PhaseTables:
    key = (str(Path(path).resolve()), Path(path).stat().st_mtime)
    tables = _LOADED.get(key)
    if tables is None:
        tables = _LOADED[key] = load_tables(path)
    if spec is not None and tables.key != spec.key():
        load_tables(path, spec)  # raises the StaleTableError that says what differs
    return tables


def default_tables(spec: TableSpec | None = None) -> PhaseTables:
    """The table for ``spec`` (default: the shipped one): a shipped file if it matches,
    else a cached build; raises :class:`StaleTableError` saying what to run if neither exists."""
    spec = spec or default_spec()
    for file in SHIPPED_TABLES.values():
        if file.exists():
            shipped = _load_shared(file)
            if shipped.key == spec.key():
                return shipped
    path = cache_path(spec)
    if path.exists():
        return _load_shared(path, spec)
    shipped = ", ".join(file.name for file in SHIPPED_TABLES.values())
    raise StaleTableError(f"no phase table for this spec (key {spec.key()}): neither a "
                          f"shipped table ({shipped}) nor {path} matches; "
                          f"{rebuild_hint(spec)}")


def covers(tables: PhaseTables, spec: TableSpec) -> bool:
    """Whether ``tables`` can stand for a table built from ``spec``: same model, base
    parameters, nodes and tolerance, and control ranges at least as wide (the model takes
    physical controls, so a wider grid serves a narrower env), and the same viscosity model
    (a table with a chemoEH viscosity axis never stands for one without).

    One-point axes: a spec's one-point activity or asymmetry axis (an env that does not act on
    it) is served by any table; a table's one-point activity or asymmetry axis serves only
    such specs.  A table's one-point viscosity axis means it does not depend on Sp -- exact
    for the decoupled model only."""
    t = tables.spec
    same = ("model", "params", "points", "rtol", "settle", "phases", "relaxation",
            "phase_relaxation", "falling_relaxation", "switch_time", "viscosity_model")
    if any(getattr(t, k) != getattr(spec, k) for k in same):
        return False
    for n, span in (("n_activity", "activity_span"), ("n_asymmetry", "max_curvature")):
        if getattr(spec, n) == 1:
            continue
        if getattr(t, n) == 1 or getattr(t, span) < getattr(spec, span) - 1e-12:
            return False
    if t.n_viscosity == 1:
        return t.model == "decoupled" or spec.n_viscosity == 1
    return t.viscosity_span >= spec.viscosity_span - 1e-12


def tables_for(spec: TableSpec, *, build: bool = False, workers: int = 1,
               log: Callable[[str], None] = print) -> PhaseTables:
    """A table that serves ``spec``: the shipped one or a cached one if it :func:`covers` it,
    else (``build=True``) one built into the cache (resumable store beside it), else
    :class:`StaleTableError` with the command that builds it."""
    candidates = [file for file in SHIPPED_TABLES.values() if file.exists()]
    folder = cache_path(spec).parent
    if folder.exists():
        candidates += sorted(folder.glob("*.npz"))
    for path in candidates:
        try:
            tables = _load_shared(path)
        except StaleTableError:
            continue  # an old table in the cache: never used, rebuilt on demand
        if covers(tables, spec):
            return tables
    if not build:
        raise StaleTableError(
            f"no phase table serves these parameters (key {spec.key()}); build one with: "
            f"flagella-gym phase-tables --store {folder / ('store-' + spec.key())} "
            f"--out {cache_path(spec)} {_flags(spec)} (base parameters other than the "
            f"default: flagella_gym.phase.tables_for(spec, build=True))")
    build_tables(spec, str(folder / f"store-{spec.key()}"), str(cache_path(spec)),
                 workers=workers, log=log)
    return _load_shared(cache_path(spec), spec)


def _flags(spec: TableSpec) -> str:
    names = ("model", "points", "activity_span", "viscosity_span", "max_curvature",
             "n_activity", "n_asymmetry", "n_viscosity", "phases", "viscosity_model")
    flags = [f"--{n.replace('_', '-')} {getattr(spec, n) or 'none'}" for n in names]
    flags += [f"--{n.replace('_', '-')} {' '.join(f'{x:g}' for x in getattr(spec, n))}"
              for n in ("relaxation", "phase_relaxation", "falling_relaxation")
              if getattr(spec, n) is not None]
    return " ".join(flags)
