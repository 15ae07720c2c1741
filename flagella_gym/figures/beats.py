"""A simulation result drawn in the style of the paper: kymographs of γ, n⁺, n⁻, the head-frame
beat cycle and, for a swimmer, the lab path (``flagella-gym plot``, ``simulate --plot``)."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from ..analysis.summary import limit_cycle, mode_of  # noqa: E402
from ..analysis.swimming import head_centre  # noqa: E402
from ..physics.geometry import head_frame_centreline  # noqa: E402

__all__ = ["plot_result"]

_KYMOGRAPHS = (("gamma", "shear angle γ", "RdBu_r"), ("n_plus", "bound fraction n⁺", "Greens"),
               ("n_minus", "bound fraction n⁻", "Blues"))


def _kymograph(ax, da: xr.DataArray, title: str, cmap: str) -> None:
    values = da.values
    symmetric = cmap == "RdBu_r"
    vmax = float(np.abs(values).max()) if symmetric else None
    mesh = ax.pcolormesh(da["time"].values, da["s"].values, values.T, shading="auto",
                         cmap=cmap, vmin=-vmax if symmetric else None, vmax=vmax,
                         rasterized=True)
    ax.set(xlabel="time (τ)", ylabel="arclength s (L)", title=title)
    plt.colorbar(mesh, ax=ax)


def _beat_cycle(ax, ds: xr.Dataset) -> None:
    """Head-frame centreline over one beat period, coloured by phase."""
    fm = mode_of(ds)
    part = limit_cycle(ds, "gamma")
    t = part["time"].values
    sel = np.flatnonzero(t >= t[-1] - fm.period)
    colours = plt.cm.viridis(np.linspace(0, 1, sel.size))
    step = max(1, sel.size // 24)
    # From γ rather than the stored x, y: swimmer files hold the lab-frame centreline there.
    hx, hy = head_frame_centreline(part.values, ds["s"].values)
    for c, k in zip(colours[::step], sel[::step]):
        ax.plot(hx[k], hy[k], color=c, lw=1)
    ax.set(aspect="equal", xlabel="x (L)", ylabel="y (L)",
           title=f"beat cycle, head frame (period {fm.period:.2f} τ)")


def _lab_path(ax, ds: xr.Dataset) -> None:
    """Head path and a few lab-frame shapes (swimmers), in the style of the paper's Fig. 6."""
    head = head_centre(ds)
    ax.plot(head[:, 0], head[:, 1], color="tab:orange", lw=1, label="head path")
    for k in np.linspace(0, ds.sizes["time"] - 1, 6).astype(int):
        ax.plot(ds["x"].values[k], ds["y"].values[k], color="k", lw=0.8, alpha=0.6)
    ax.set(aspect="equal", xlabel="x (L)", ylabel="y (L)", title="lab frame")
    ax.legend(loc="best", fontsize=8)


def plot_result(ds: xr.Dataset, path: str | os.PathLike, window: float | None = None) -> None:
    """Kymographs of γ, n⁺, n⁻ over the last ``window`` τ (default: 4 periods), the beat cycle
    in the head frame and, for swimmers, the lab-frame path."""
    t = ds["time"].values
    try:
        period = mode_of(ds).period
    except ValueError:
        period = (t[-1] - t[0]) / 4
    window = window or min(4.0 * period, t[-1] - t[0])
    recent = ds.sel(time=slice(t[-1] - window, None))
    swimming = "theta0" in ds
    fig, axes = plt.subplots(2, 3 if swimming else 2, figsize=(16 if swimming else 11, 8),
                             constrained_layout=True)
    for ax, (name, title, cmap) in zip(axes.flat, _KYMOGRAPHS):
        _kymograph(ax, recent[name], title, cmap)
    if np.ptp(ds["gamma"].values) > 0:
        _beat_cycle(axes.flat[3], ds)
    if swimming:
        _lab_path(axes.flat[4], ds)
        axes.flat[5].axis("off")
    params = ", ".join(f"{k} = {ds.attrs[k]:g}" for k in ("mu", "mu_a", "eta", "zeta")
                       if k in ds.attrs)
    fig.suptitle(f"{ds.attrs.get('model', '').upper()} model: {params}")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
