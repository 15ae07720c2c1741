"""An assembled phase table (:class:`PhaseTables`) and its file: what it holds, how it is
saved and read back, and the check that it was built from the spec asked for.

A table samples each cycle of its grid (:mod:`.table_spec`) at ``phases`` equally spaced *table
phases* ψ ∈ [0, 1):

* ``velocity`` (…, M, 3): head-frame body velocity (U_x, U_y, Ω) of the base, L/τ and rad/τ;
* ``gamma``, ``n_plus``, ``n_minus`` (…, M, m): shear angle (rad) and bound fractions at all m
  arclength nodes (so any sensor layout can be served), on 16-bit levels per grid point
  (error bound in :mod:`.field_codec`; stored compressed);
* ``period`` (…): T(u), τ;
* ``isochron_offset`` o (…): the model's phase is φ = ψ − o(u) (:mod:`.isochrons`);
* ``snapshot_phase`` (…): the model phase φ of the cached limit-cycle snapshot 0 of u
  (:func:`flagella_gym.simulation.limit_cycle.limit_cycle`; at viscosity points the cycle of
  the viscosity model); snapshot k sits at φ ≈ snapshot_phase + k / (number of snapshots)
  (:meth:`PhaseTables.snapshot_phases`).

The file is one ``.npz`` with a JSON header (spec, format, key).  Loading checks the format and
the key (a hash of the spec: model, parameters, solver options, grid, phases, settle time,
transient constants, switch time; and of the format) against what the caller asks for: a
mismatch raises :class:`~.table_spec.StaleTableError` saying which command rebuilds it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sweeps.store import atomic_write
from . import field_codec
from .table_spec import FORMAT, StaleTableError, TableSpec

__all__ = ["PhaseTables", "load_tables", "FIELD_NAMES", "rebuild_hint"]

#: the quantised field arrays, each stored as ``<name>.levels``/``.lo``/``.hi``/``.shape``
FIELD_NAMES = ("gamma", "n_plus", "n_minus")


@dataclass(frozen=True)
class PhaseTables:
    """An assembled table (see the module docstring for the arrays; the phase convention is
    :mod:`.assembly`'s)."""

    spec: TableSpec
    velocity: np.ndarray        # (na, nc, nv, M, 3) float64
    gamma: np.ndarray           # (na, nc, nv, M, m) float32
    n_plus: np.ndarray
    n_minus: np.ndarray
    period: np.ndarray          # (na, nc, nv) float64
    snapshot_phase: np.ndarray  # (na, nc, nv) float64
    cycle_period: np.ndarray    # (na, nc, nv): the cached cycle's period estimate (snapshot spacing × 16)
    #: (na, nc, nv): isochron offset o, periods; the samples are looked up at ψ = φ + o
    isochron_offset: np.ndarray | None = None

    @property
    def key(self) -> str:
        return self.spec.key()

    def save(self, path: str | Path) -> None:
        """Write to ``path`` (.npz, atomically)."""
        header = json.dumps({"format": FORMAT, "key": self.key, "spec": self.spec.as_dict()},
                            sort_keys=True)
        arrays = {"header": np.array(header), "velocity": self.velocity,
                  **{f"{name}.{part}": value for name in FIELD_NAMES
                     for part, value in field_codec.encode(getattr(self, name)).items()},
                  "period": self.period, "snapshot_phase": self.snapshot_phase,
                  "cycle_period": self.cycle_period,
                  "isochron_offset": (np.zeros(self.period.shape) if self.isochron_offset is None
                                      else self.isochron_offset)}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write(str(path), lambda tmp: np.savez_compressed(tmp, **arrays))

    def snapshot_phases(self, index: tuple[int, int, int], snapshots: int = 16) -> np.ndarray:
        """Phase φ of each of the ``snapshots`` cached limit-cycle snapshots of grid point
        ``index``, shape (snapshots,) (for the base point: k / snapshots up to the ~1e-3
        relative error of the cached cycle's period, by which the snapshots are spaced)."""
        spacing = self.cycle_period[index] / self.period[index] / snapshots
        return np.mod(self.snapshot_phase[index] + np.arange(snapshots) * spacing, 1.0)

    def base_index(self) -> tuple[int, int, int]:
        """Grid index of the base control (actions 0)."""
        s = self.spec
        return (s.n_activity // 2, s.n_asymmetry // 2, s.n_viscosity // 2)


def rebuild_hint(spec: TableSpec) -> str:
    return ("rebuild it with `flagella-gym phase-tables` (Python: "
            "flagella_gym.phase.build_tables(spec, store_path)) for the spec you need")


def load_tables(path: str | Path, spec: TableSpec | None = None) -> PhaseTables:
    """Read a table; if ``spec`` is given it must be the spec the table was built from.

    Raises:
        StaleTableError: wrong format version, a header whose key does not match its own spec
            (edited or corrupted), or a table built from another spec than ``spec``.
    """
    with np.load(path) as data:
        header = json.loads(str(data["header"]))
        if header.get("format") != FORMAT:
            raise StaleTableError(f"phase table {path}: format {header.get('format')!r}, this "
                                  f"version reads format {FORMAT}; {rebuild_hint(spec)}")
        stored = TableSpec.from_dict(header["spec"])
        if stored.key() != header["key"]:
            raise StaleTableError(f"phase table {path}: its key {header['key']} does not match "
                                  f"its own header (edited or corrupted); {rebuild_hint(spec)}")
        if spec is not None and spec.key() != stored.key():
            asked, held = spec.as_dict(), stored.as_dict()
            diff = {k: (asked.get(k), held.get(k)) for k in sorted(asked.keys() | held.keys())
                    if asked.get(k) != held.get(k)}
            raise StaleTableError(f"phase table {path} was built from another spec "
                                  f"(asked, stored): {diff}; {rebuild_hint(spec)}")
        arrays = {k: data[k] for k in ("velocity", "period", "snapshot_phase", "cycle_period",
                                       "isochron_offset")}
        for name in FIELD_NAMES:
            arrays[name] = field_codec.decode({part: data[f"{name}.{part}"] for part in
                                               ("levels", "lo", "hi", "shape")})
    shape = (stored.n_activity, stored.n_asymmetry, stored.n_viscosity)
    for k in ("velocity", "gamma", "n_plus", "n_minus"):
        if arrays[k].shape[:4] != shape + (stored.phases,):
            raise StaleTableError(f"phase table {path}: {k} has shape {arrays[k].shape}, its "
                                  f"header says {shape + (stored.phases,)}")
    return PhaseTables(stored, **arrays)
