"""Entity paths, timelines, colour maps and blueprints shared by every flagella-gym recording.

Timelines: ``step`` (env step or output sample, sequence) and ``sim_time`` (simulated time; one
second of the timeline is one τ).  Spatial entities are logged as (x, −y) because rerun's 2D
views point y downward; flipping keeps the lab frame's orientation (counter-clockwise is
counter-clockwise on screen).

Entity paths (episode recordings; simulation recordings use the ones that apply):

=========================  =======================================================
``lab/field``              concentration, log10 colour-mapped image (static)
``lab/source``             the source (static)
``lab/swimmer``            lab-frame centreline, each step
``lab/head``               head centre, each step
``lab/path``               head path so far, each step
``head_frame/shape``       centreline in the head frame, each step
``flagellum/gamma``        γ(s) along the flagellum (bar chart), each step
``flagellum/n_plus``       n⁺(s), each step
``flagellum/n_minus``      n⁻(s), each step
``kymograph/gamma``        γ(step, s) tensor, at episode end
``scalars/...``            reward, return, action/<name>, params/<name>, concentration,
                           speed, distance_to_source
=========================  =======================================================
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

__all__ = ["APPLICATION_ID", "flip", "new_stream", "set_times", "colour_image",
           "log_flagellum", "log_lab", "episode_blueprint", "result_blueprint", "close_stream"]

APPLICATION_ID = "flagella-gym"


def flip(points: np.ndarray) -> np.ndarray:
    """(n, 2) lab points → rerun 2D coordinates (x, −y)."""
    out = np.array(points, dtype=float, copy=True).reshape(-1, 2)
    out[:, 1] *= -1.0
    return out


def new_stream(recording_name: str, path: str | None, viewer: bool) -> rr.RecordingStream:
    """A private recording stream writing to ``path`` (.rrd) and/or a spawned viewer.

    Log times are off: the recorded data depend on the episode only, not on the wall clock.
    """
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_name)
    rec.set_log_time_enabled(False)
    if viewer:
        rec.spawn()
    if path is not None:
        if viewer:
            rec.set_sinks(rr.GrpcSink(), rr.FileSink(path))
        else:
            rec.save(path)
    return rec


def close_stream(rec: rr.RecordingStream) -> None:
    """Flush everything and finish the file (writes its footer)."""
    rec.flush()
    rec.disconnect()


def set_times(rec: rr.RecordingStream, step: int, sim_time: float) -> None:
    """Position ``rec`` on both timelines (sim_time in τ, shown as seconds)."""
    rec.set_time("step", sequence=int(step))
    rec.set_time("sim_time", duration=float(sim_time))


def log_flagellum(rec: rr.RecordingStream, s: np.ndarray, gamma: np.ndarray,
                  n_plus: np.ndarray, n_minus: np.ndarray) -> None:
    """The head-frame shape and γ, n⁺, n⁻ along s (arrays (m,)) at the current time."""
    from ..physics.geometry import head_frame_centreline
    hx, hy = head_frame_centreline(gamma, s)
    rec.log("head_frame/shape", rr.LineStrips2D([flip(np.stack([hx, hy], -1))], radii=0.008))
    for name, values in (("gamma", gamma), ("n_plus", n_plus), ("n_minus", n_minus)):
        rec.log(f"flagellum/{name}", rr.BarChart(values, abscissa=s))


def log_lab(rec: rr.RecordingStream, x: np.ndarray, y: np.ndarray, head: np.ndarray,
            head_radius: float, path: np.ndarray) -> None:
    """Lab-frame centreline (m,), head centre (2,) and head path (n, 2), L."""
    rec.log("lab/swimmer", rr.LineStrips2D([flip(np.stack([x, y], -1))], colors=[[20, 20, 20]],
                                           radii=0.008))
    rec.log("lab/head", rr.Points2D(flip(head), radii=head_radius, colors=[[31, 119, 180]]))
    rec.log("lab/path", rr.LineStrips2D([flip(path)], colors=[[255, 127, 14]], radii=0.01))


def colour_image(values: np.ndarray, vmin: float, vmax: float, cmap: str) -> np.ndarray:
    """(h, w) values → (h, w, 3) uint8 through a matplotlib colour map."""
    from matplotlib import colormaps
    scaled = np.clip((np.asarray(values, float) - vmin) / (vmax - vmin), 0.0, 1.0)
    return (colormaps[cmap](scaled)[..., :3] * 255).astype(np.uint8)


def episode_blueprint() -> rrb.Blueprint:
    """Lab frame left; head-frame shape, fields along s and kymograph centre; scalars right."""
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial2DView(origin="lab", name="lab frame"),
        rrb.Vertical(rrb.Spatial2DView(origin="head_frame", name="head-frame shape"),
                     rrb.BarChartView(origin="flagellum/gamma", name="γ(s)"),
                     rrb.Horizontal(rrb.BarChartView(origin="flagellum/n_plus", name="n⁺(s)"),
                                    rrb.BarChartView(origin="flagellum/n_minus", name="n⁻(s)")),
                     rrb.TensorView(origin="kymograph/gamma", name="kymograph γ")),
        rrb.Vertical(rrb.TimeSeriesView(origin="scalars/reward", name="reward"),
                     rrb.TimeSeriesView(origin="scalars/return", name="return"),
                     rrb.TimeSeriesView(origin="scalars/action", name="actions"),
                     rrb.TimeSeriesView(origin="scalars/params", name="physical parameters"),
                     rrb.TimeSeriesView(origin="scalars/concentration", name="concentration"),
                     rrb.TimeSeriesView(origin="scalars/speed", name="speed")),
        column_shares=[2, 2, 1.5]), collapse_panels=False)


def result_blueprint(swimming: bool) -> rrb.Blueprint:
    """Simulation result: shapes (lab and head frame), fields along s, kymographs."""
    shapes = [rrb.Spatial2DView(origin="head_frame", name="head-frame shape")]
    if swimming:
        shapes.insert(0, rrb.Spatial2DView(origin="lab", name="lab frame"))
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(*shapes),
        rrb.Vertical(rrb.BarChartView(origin="flagellum/gamma", name="γ(s)"),
                     rrb.BarChartView(origin="flagellum/n_plus", name="n⁺(s)"),
                     rrb.BarChartView(origin="flagellum/n_minus", name="n⁻(s)")),
        rrb.Vertical(rrb.TensorView(origin="kymograph/gamma", name="kymograph γ"),
                     rrb.TensorView(origin="kymograph/n_plus", name="kymograph n⁺"),
                     rrb.TensorView(origin="kymograph/n_minus", name="kymograph n⁻"))))
