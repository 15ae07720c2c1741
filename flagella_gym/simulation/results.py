"""Simulation results as labelled arrays (xarray), saved to and loaded from netCDF.

Layout (the contract other tools read):

* variables ``gamma``, ``n_plus``, ``n_minus`` (and per model more) on dims (``time``, ``s``);
  ``x``, ``y`` the centreline (head frame for RD) on the same dims;
* coordinates ``time`` (units of τ) and ``s`` (arclength, 0 … 1, units of L);
* every parameter as an attribute under its own name (``mu``, ``mu_a``, ``eta``, ``zeta``,
  ``f_star``, ``lam``, ``curvature``, ``feedback`` as 0/1 …), plus ``model``, ``status``
  (``completed`` or ``failed``), ``failure_reason``, ``failure_time`` and solver statistics
  prefixed ``solver_``.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

import numpy as np
import xarray as xr

from ..physics.geometry import head_frame_centreline  # noqa: F401  (the layout's centreline)

__all__ = ["make_dataset", "save", "load", "head_frame_centreline"]


def _attr_value(value: Any) -> Any:
    """netCDF attributes take numbers and strings only."""
    if isinstance(value, bool):
        return int(value)
    if value is None:
        return ""
    return value


def make_dataset(time: np.ndarray, s: np.ndarray, fields: Mapping[str, np.ndarray],
                 attrs: Mapping[str, Any], series: Mapping[str, np.ndarray] | None = None
                 ) -> xr.Dataset:
    """Build a result Dataset.

    Args:
        time: output times (n_t,), units of τ.
        s: arclength nodes (m,).
        fields: name -> array (n_t, m).
        attrs: parameters and run metadata (stored as attributes).
        series: name -> array (n_t,) for quantities on ``time`` only (e.g. base position).
    """
    data = {name: (("time", "s"), np.asarray(v)) for name, v in fields.items()}
    for name, v in (series or {}).items():
        data[name] = (("time",), np.asarray(v))
    ds = xr.Dataset(data, coords={"time": ("time", np.asarray(time)), "s": ("s", np.asarray(s))})
    ds["time"].attrs["units"] = "tau"
    ds["s"].attrs["units"] = "L"
    ds.attrs.update({k: _attr_value(v) for k, v in attrs.items()})
    return ds


def save(ds: xr.Dataset, path: str | os.PathLike) -> None:
    """Write ``ds`` to netCDF-4 (data variables compressed, zlib level 1); the parent folder is
    created if needed.  :func:`load` (any netCDF reader) reads it back unchanged.

    Written through netCDF4 directly, not ``Dataset.to_netcdf``: with dask installed (it is,
    for the sweeps) xarray's writer imports dask.distributed to choose a lock, which costs a
    short ``simulate --out`` a quarter of a second (``bench cli``).
    """
    import netCDF4
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        for dim, size in ds.sizes.items():
            nc.createDimension(dim, size)
        for name, variable in ds.variables.items():
            out = nc.createVariable(name, variable.dtype, variable.dims,
                                    zlib=name in ds.data_vars, complevel=1)
            out.setncatts({k: _attr_value(v) for k, v in variable.attrs.items()})
            out[...] = variable.values
        nc.setncatts({k: _attr_value(v) for k, v in ds.attrs.items()})


def load(path: str | os.PathLike) -> xr.Dataset:
    """Read a result written by :func:`save` fully into memory (ValueError naming the file if
    it is missing or not a netCDF result)."""
    if not os.path.isfile(path):
        raise ValueError(f"RESULT: no such file {str(path)!r}")
    try:
        with xr.open_dataset(path) as ds:
            return ds.load()
    except (OSError, ValueError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0].split(". ")[0]
        raise ValueError(f"RESULT {str(path)!r}: not a netCDF result file ({first})") from None
