"""Read a flagella-gym ``.rrd`` file back with rerun's own chunk API (for checks and analysis)."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import rerun.chunk as rc

__all__ = ["read_columns", "read_scalars", "read_tensor"]


def read_columns(path: str) -> dict[str, dict[str, list]]:
    """Every entity path → {column name → values}, rows in step order (static rows first).

    Column names are rerun's (``step``, ``sim_time``, ``Scalars:scalars``,
    ``LineStrips2D:strips``, …).
    """
    rows: dict[str, list[dict]] = defaultdict(list)
    for chunk in rc.RrdReader(path).stream().to_chunks():
        table = chunk.to_record_batch().to_pydict()
        n = chunk.num_rows
        for i in range(n):
            rows[chunk.entity_path].append({k: v[i] for k, v in table.items()})
    out: dict[str, dict[str, list]] = {}
    for entity, entity_rows in rows.items():
        entity_rows.sort(key=lambda r: (r.get("step") is not None, r.get("step") or 0))
        names = sorted({k for r in entity_rows for k in r})
        out[entity] = {k: [r.get(k) for r in entity_rows] for k in names}
    return out


def read_scalars(path: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``scalars/...`` entity → (steps (n,), values (n,))."""
    out = {}
    for entity, cols in read_columns(path).items():
        if "Scalars:scalars" in cols:
            steps = np.array(cols["step"], dtype=int)
            values = np.array([v[0] for v in cols["Scalars:scalars"]], dtype=float)
            out[entity.lstrip("/")] = (steps, values)
    return out


def read_tensor(path: str, entity: str) -> np.ndarray:
    """The last ``Tensor`` logged at ``entity`` (e.g. ``"kymograph/gamma"``), with its shape."""
    cols = read_columns(path)["/" + entity.lstrip("/")]
    tensor = cols["Tensor:data"][-1][0]
    return np.asarray(tensor["buffer"]).reshape(tensor["shape"])
