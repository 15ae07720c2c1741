"""Record a simulation result (the Dataset of :func:`flagella_gym.simulation.simulate`) to rerun.

Same entity paths as episode recordings (:mod:`.layout`): shapes each output time, fields along
s as bar charts, kymographs of γ, n⁺, n⁻ (time × s), and for swimmers the lab-frame centreline,
head and path.
"""

from __future__ import annotations

import rerun as rr
import xarray as xr

from ..analysis.swimming import head_centre
from .layout import close_stream, log_flagellum, log_lab, new_stream, result_blueprint, set_times

__all__ = ["record_result"]


def record_result(ds: xr.Dataset, path: str | None, max_frames: int = 2000,
                  viewer: bool = False) -> str | None:
    """Write ``ds`` to the ``.rrd`` file ``path`` (and/or a spawned viewer).

    Args:
        ds: a result with ``gamma``, ``n_plus``, ``n_minus`` on (time, s); swimmers also
            ``x``, ``y`` (lab frame) and ``x0``, ``y0``.
        path: output file, or None with ``viewer=True``.
        max_frames: at most this many output times are logged per-frame (evenly strided);
            kymographs keep every time.
    Returns the path written.
    """
    if path is None and not viewer:
        raise ValueError("record_result needs a path or viewer=True")
    if not isinstance(max_frames, int) or max_frames < 1:
        raise ValueError(f"max_frames must be an integer in [1, inf), got {max_frames!r}")
    swimming = "theta" in ds
    rec = new_stream(f"simulation-{ds.attrs.get('model', 'rd')}", path, viewer)
    try:
        rec.send_blueprint(result_blueprint(swimming))
        _log_frames(rec, ds, max(1, -(-ds.sizes["time"] // max_frames)), swimming)
        for name in ("gamma", "n_plus", "n_minus"):
            rec.log(f"kymograph/{name}", rr.Tensor(ds[name].values, dim_names=("time", "s")),
                    static=True)
    finally:
        close_stream(rec)
    return path


def _log_frames(rec: rr.RecordingStream, ds: xr.Dataset, stride: int, swimming: bool) -> None:
    s = ds["s"].values
    times = ds["time"].values
    gamma, n_plus, n_minus = (ds[k].values for k in ("gamma", "n_plus", "n_minus"))
    head = head_centre(ds) if swimming else None
    for k, i in enumerate(range(0, len(times), stride)):
        set_times(rec, k, times[i])
        log_flagellum(rec, s, gamma[i], n_plus[i], n_minus[i])
        if head is not None:
            log_lab(rec, ds["x"].values[i], ds["y"].values[i], head[i],
                    float(ds.attrs["head_major"]), head[:i + 1:stride])

