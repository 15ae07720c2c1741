"""Figures of fits to measured beats: one fit's modes and beat cycles (:func:`plot_fit`), a batch
fit's data-vs-fit modes per cell and parameter scatter (:func:`plot_cells`), and the
RD-vs-linear comparison (:func:`plot_comparison`, the layout of the paper's Fig. 7)."""

from __future__ import annotations

import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..fitting.cells import CellFit  # noqa: E402
from ..physics.geometry import head_frame_centreline  # noqa: E402

__all__ = ["plot_fit", "plot_cells", "plot_comparison"]


def _aligned(fit_mode: np.ndarray, data_mode: np.ndarray) -> np.ndarray:
    """``fit_mode`` times the phase factor that aligns it with ``data_mode`` (as in R²)."""
    overlap = np.vdot(fit_mode, data_mode)
    return fit_mode * (overlap / abs(overlap) if abs(overlap) > 0 else 1.0)


def _mode_panel(ax, cell: CellFit, colour: str = "tab:red", label: str = "fit") -> None:
    """Re and Im of the data (black) and the phase-aligned fit along s."""
    fit = _aligned(cell.fit_mode, cell.data_mode)
    for part, name, ls in ((np.real, "Re", "-"), (np.imag, "Im", "--")):
        ax.plot(cell.s, part(cell.data_mode), "k", ls=ls, lw=1, label=f"{name} data")
        ax.plot(cell.s, part(fit), color=colour, ls=ls, lw=1.2, label=f"{name} {label}")


def _grid(n_panels: int) -> tuple[plt.Figure, np.ndarray]:
    cols = min(4, n_panels)
    rows = math.ceil(n_panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False,
                             constrained_layout=True)
    for ax in axes.flat[n_panels:]:
        ax.axis("off")
    return fig, axes


def plot_cells(cells: list[CellFit], path: str, title: str = "") -> str:
    """One panel per cell (data vs fit mode, its R²) and a parameter scatter: μa vs η coloured
    by ζ for RD fits, the two response parameters for linear fits.  Returns the PNG's path."""
    fig, axes = _grid(len(cells) + 1)
    for ax, cell in zip(axes.flat, cells):
        _mode_panel(ax, cell)
        ax.set_title(f"{os.path.basename(cell.summary.get('file', ''))[-28:]}  "
                     f"R² {cell.summary['r2']:.3f}", fontsize=8)
        ax.set_xlabel("s (L)", fontsize=8)
    axes.flat[0].legend(fontsize=6)
    ax = axes.flat[len(cells)]
    rows = [c.summary for c in cells]
    if rows and rows[0].get("model") == "rd":
        points = ax.scatter([r["mu_a"] for r in rows], [r["eta"] for r in rows],
                            c=[r["zeta"] for r in rows], cmap="viridis", vmin=0, vmax=1)
        fig.colorbar(points, ax=ax, label="ζ")
        ax.set(xlabel="μa", ylabel="η", title="fitted parameters")
    elif rows:
        second = "chi_imag" if rows[0]["model"] == "linear-sliding" else "beta_imag"
        ax.scatter([r["chi_real"] for r in rows], [r[second] for r in rows],
                   c=[r["r2"] for r in rows], cmap="viridis")
        ax.set(xlabel="χ′ (a²L²/κ)", ylabel=("χ″ (a²L²/κ)" if second == "chi_imag"
                                             else "β″ (aL/κ)"), title="fitted responses")
    fig.suptitle(title)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return os.path.abspath(path)


def plot_comparison(fits: dict[str, list[CellFit]], path: str, title: str = "") -> str:
    """Rows of cells, columns of models: data vs each model's fit (paper Fig. 7's layout)."""
    models = list(fits)
    n = len(fits[models[0]])
    colours = {"rd": "tab:red", "linear-sliding": "tab:blue", "linear-curvature": "tab:green"}
    fig, axes = plt.subplots(n, len(models), figsize=(3.6 * len(models), 2.6 * n),
                             squeeze=False, constrained_layout=True)
    for j, model in enumerate(models):
        for i, cell in enumerate(fits[model]):
            _mode_panel(axes[i, j], cell, colours.get(model, "tab:red"), model)
            axes[i, j].set_title(f"{os.path.basename(cell.summary['file'])[-24:]}: {model} "
                                 f"R² {cell.summary['r2']:.3f}", fontsize=8)
    axes[0, 0].legend(fontsize=6)
    fig.suptitle(title)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return os.path.abspath(path)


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
