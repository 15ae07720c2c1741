"""The on-disk sweep store: one record per finished run, written atomically.

Layout of ``STORE/``::

    spec.json              the last spec run into this store (for reference)
    records/<run_id>.json  one per finished run (completed or failed): parameters, status,
                           reason, measures -- the source of truth
    modes/<run_id>.npz     fundamental mode (s, mode, mean, omega) of completed runs
    arrays/<run_id>.nc     full labelled arrays (output = "arrays")
    summary.parquet        table of all records (rebuilt from records/)

Every file is written to a temporary name and renamed into place (atomic on POSIX), and a
record is written only after its data files, so a sweep killed at any moment leaves complete
entries only; the next run recomputes just what has no record.
"""

from __future__ import annotations

import glob
import json
import math
import os
import tempfile
from typing import Any, Callable

import numpy as np
import pandas as pd

__all__ = ["SweepStore", "atomic_write"]


def atomic_write(path: str, write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` then rename the temporary file to ``path``."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=os.path.splitext(path)[1])
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class SweepStore:
    """A sweep's folder (created on first use)."""

    def __init__(self, path: str):
        self.path = os.path.abspath(path)
        if os.path.exists(self.path) and not os.path.isdir(self.path):
            raise ValueError(f"store {path!r} is a file, not a sweep store folder")
        for sub in ("records", "modes", "arrays"):
            os.makedirs(os.path.join(self.path, sub), exist_ok=True)

    def file(self, kind: str, run_id: str) -> str:
        """Path of a run's ``record`` (.json), ``mode`` (.npz) or ``arrays`` (.nc) file."""
        ext = {"record": ("records", ".json"), "mode": ("modes", ".npz"),
               "arrays": ("arrays", ".nc")}[kind]
        return os.path.join(self.path, ext[0], run_id + ext[1])

    def remove_stale_temporaries(self) -> int:
        """Delete half-written ``.tmp-*`` files (from a killed sweep); returns how many."""
        stale = glob.glob(os.path.join(self.path, "**", ".tmp-*"), recursive=True)
        for path in stale:
            os.unlink(path)
        return len(stale)

    # -- records -----------------------------------------------------------------------
    def done_ids(self) -> set[str]:
        """Runs with a record (finished, whatever their status)."""
        return {os.path.basename(p)[:-5]
                for p in glob.glob(os.path.join(self.path, "records", "*.json"))}

    def write_record(self, record: dict[str, Any]) -> None:
        text = json.dumps(_json_safe(record), sort_keys=True)

        def write(tmp: str) -> None:
            with open(tmp, "w") as f:
                f.write(text)
        atomic_write(self.file("record", record["run_id"]), write)

    def record(self, run_id: str) -> dict[str, Any]:
        """One run's record."""
        with open(self.file("record", run_id)) as f:
            return json.load(f)

    def records(self) -> list[dict[str, Any]]:
        out = []
        for path in sorted(glob.glob(os.path.join(self.path, "records", "*.json"))):
            with open(path) as f:
                out.append(json.load(f))
        return out

    def write_spec(self, spec: dict[str, Any]) -> None:
        def write(tmp: str) -> None:
            with open(tmp, "w") as f:
                json.dump(_json_safe(spec), f, indent=2)
        atomic_write(os.path.join(self.path, "spec.json"), write)

    # -- summary table -----------------------------------------------------------------
    def summary(self, records: list[dict[str, Any]] | None = None) -> pd.DataFrame:
        """One row per record (``records``: already read ones, default all): run_id, model,
        parameters, status, reason and measures (nested dicts flattened with dots)."""
        rows = self.records() if records is None else records
        if not rows:
            return pd.DataFrame(columns=["run_id", "status"])
        return pd.json_normalize(rows).sort_values("run_id").reset_index(drop=True)

    def write_summary(self, records: list[dict[str, Any]] | None = None) -> str:
        """Rebuild ``summary.parquet`` from the records; returns its path."""
        path = os.path.join(self.path, "summary.parquet")
        table = self.summary(records)
        atomic_write(path, lambda tmp: table.to_parquet(tmp, index=False))
        return path

    # -- modes -------------------------------------------------------------------------
    def write_mode(self, run_id: str, s: np.ndarray, mode: np.ndarray, mean: np.ndarray,
                   omega: float) -> None:
        atomic_write(self.file("mode", run_id),
                     lambda tmp: np.savez(tmp, s=s, mode=mode, mean=mean, omega=omega))

    def mode(self, run_id: str) -> dict[str, np.ndarray]:
        """The stored fundamental mode: ``s`` (m,), ``mode`` complex (m,), ``mean``, ``omega``."""
        with np.load(self.file("mode", run_id)) as data:
            return {k: data[k] for k in data.files}
