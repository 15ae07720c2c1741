"""Record a simulation result (the Dataset of :func:`flagella_gym.simulation.simulate`) to rerun.

Same entity paths as episode recordings (:mod:`.layout`): shapes each output time, fields along
s as bar charts, kymographs of γ, n⁺, n⁻ (time × s), and for swimmers the lab-frame centreline,
head and path.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import xarray as xr

from ..analysis.swimming import head_centre
from ..results import head_frame_centreline
from .layout import close_stream, flip, new_stream, result_blueprint, set_times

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
    hx, hy = head_frame_centreline(gamma, s)
    head = head_centre(ds) if swimming else None
    for k, i in enumerate(range(0, len(times), stride)):
        set_times(rec, k, times[i])
        rec.log("head_frame/shape", rr.LineStrips2D([flip(np.stack([hx[i], hy[i]], -1))],
                                                    radii=0.008))
        for name, values in (("gamma", gamma), ("n_plus", n_plus), ("n_minus", n_minus)):
            rec.log(f"flagellum/{name}", rr.BarChart(values[i], abscissa=s))
        if head is not None:
            lab = np.stack([ds["x"].values[i], ds["y"].values[i]], -1)
            rec.log("lab/swimmer", rr.LineStrips2D([flip(lab)], colors=[[20, 20, 20]],
                                                   radii=0.008))
            rec.log("lab/head", rr.Points2D(flip(head[i]), radii=ds.attrs["head_major"],
                                            colors=[[31, 119, 180]]))
            rec.log("lab/path", rr.LineStrips2D([flip(head[:i + 1:stride])],
                                                colors=[[255, 127, 14]], radii=0.01))

