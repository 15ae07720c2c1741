"""Figures in the style of the paper: kymographs and head-frame beat cycles (matplotlib, Agg)."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .analysis.summary import limit_cycle, mode_of  # noqa: E402
from .results import head_frame_centreline  # noqa: E402

__all__ = ["plot_result", "plot_fit"]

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
    from .analysis.swimming import head_centre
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


def plot_fit(data_mode: np.ndarray, s: np.ndarray, fit_mode: np.ndarray, path: str,
             title: str = "") -> None:
    """Data vs fitted first mode along s (real, imaginary parts; fit phase-aligned) and the
    beat cycles they make (ψ = 2 Re(mode e^{iφ}) in the head frame)."""
    overlap = np.vdot(fit_mode, data_mode)
    aligned = fit_mode * (overlap / abs(overlap) if abs(overlap) > 0 else 1.0)
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(14, 4), constrained_layout=True)
    for part, name, ls in ((np.real, "Re", "-"), (np.imag, "Im", "--")):
        ax.plot(s, part(data_mode), "k" + ls, label=f"{name} data")
        ax.plot(s, part(aligned), "tab:red", ls=ls, label=f"{name} fit")
    ax.set(xlabel="arclength s (L)", ylabel="first mode (rad)", title="fundamental mode")
    ax.legend(fontsize=8)
    for axis, mode, name in ((bx, data_mode, "data"), (cx, aligned, "fit")):
        phases = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        colours = plt.cm.viridis(np.linspace(0, 1, phases.size))
        for phase, colour in zip(phases, colours):
            hx, hy = head_frame_centreline(2.0 * np.real(mode * np.exp(1j * phase)), s)
            axis.plot(hx, hy, color=colour, lw=1)
        axis.set(aspect="equal", xlabel="x (L)", ylabel="y (L)",
                 title=f"beat from the mode: {name}")
    fig.suptitle(title)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
