"""Fit a set of cells like the paper's table: per-cell fits, mean ± sd, CSV, and the
RD-vs-linear-response comparison (paper Fig. 7, SM Tab. S2).

Every cell is fitted on its own; the table's statistics are numpy's mean and sample standard
deviation (ddof = 1, as for the paper's n = 10 cells per strain) over the cells that have the
value.  RD fits rank the sweep store(s) read once for all cells.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..analysis.waveforms import ModeData, load_mode
from .linear_response import fit_linear
from .sweep_fit import fit, load_sweep_modes

__all__ = ["MODELS", "CELL_KEYS", "CellFit", "fit_cell", "fit_cells", "mean_sd",
           "batch_summary", "write_csv", "compare_models", "comparison_table",
           "format_comparison"]

MODELS = ("rd", "linear-sliding", "linear-curvature")
# The keys every cell's summary carries (the fit contract); RD parameters are None for the
# linear models.
CELL_KEYS = ("r2", "mu", "mu_a", "eta", "zeta", "epsilon")
_NEED_SWEEP = "sweep: --sweep STORE is required for --model rd (the linear models need none)"


@dataclass
class CellFit:
    """One cell's fit: its JSON-ready ``summary`` (file, model, r2, mu, mu_a, eta, zeta,
    epsilon, ...), and the data and fitted first modes on ``s`` (fit phase-free; for plots)."""

    summary: dict
    s: np.ndarray
    data_mode: np.ndarray
    fit_mode: np.ndarray


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")


def fit_cell(data: ModeData, model: str, sweep=None, refine_fit: bool = False,
             max_evaluations: int = 30, omega_bar: float | None = None,
             log: Callable[[str], None] = lambda *_: None) -> CellFit:
    """Fit one cell's first mode with ``model`` (``rd`` needs ``sweep``: stores or
    :class:`.fitting.SweepModes`)."""
    _check_model(model)
    if model == "rd":
        if sweep is None:
            raise ValueError(_NEED_SWEEP)
        result = fit(data, sweep, refine_fit=refine_fit, max_evaluations=max_evaluations,
                     log=log)
        summary = {"model": "rd", "r2": result.r2, **result.params,
                   "epsilon": result.epsilon, "params": result.params,
                   "tau_seconds": result.tau_seconds,
                   "data_frequency_hz": data.omega / 2 / math.pi,
                   "grid_best": result.grid_best, "refined": refine_fit,
                   "evaluations": result.evaluations}
        return CellFit(summary, result.s, data.on(result.s), result.model_mode)
    lin = fit_linear(data, model.removeprefix("linear-"), omega_bar=omega_bar)
    summary = {**{k: None for k in CELL_KEYS}, **lin.summary(),
               "data_frequency_hz": data.omega / 2 / math.pi}
    return CellFit(summary, lin.s, np.asarray(data.mode, complex), lin.mode)


def fit_cells(paths: list[str], model: str, stores=None, refine_fit: bool = False,
              max_evaluations: int = 30, omega_bar: float | None = None, cell: int = 0,
              fps: float = 90.0, log: Callable[[str], None] = lambda *_: None
              ) -> list[CellFit]:
    """Fit every file of ``paths`` (one cell each; MAT files: cell array index ``cell`` at
    ``fps``), in order; each summary carries its ``file``."""
    _check_model(model)
    sweep = None
    if model == "rd":
        if not stores:
            raise ValueError(_NEED_SWEEP)
        sweep = load_sweep_modes(stores)
    out = []
    for path in paths:
        data = load_mode(path, cell=cell, fps=fps)
        try:
            result = fit_cell(data, model, sweep, refine_fit, max_evaluations, omega_bar, log)
        except ValueError as exc:  # say which cell of the batch could not be fitted
            raise ValueError(f"{path}: {exc}") from None
        result.summary = {"file": os.path.abspath(path), **result.summary}
        log(f"{os.path.basename(path)}: {model} R² {result.summary['r2']:.4f}")
        out.append(result)
    return out


def mean_sd(rows: list[dict], keys=CELL_KEYS) -> tuple[dict, dict]:
    """Mean and sample sd (ddof = 1; None with fewer than two values) of each key of ``keys``
    over the rows holding a finite number for it (None if none does)."""
    mean, sd = {}, {}
    for key in keys:
        values = np.array([r[key] for r in rows
                           if isinstance(r.get(key), (int, float)) and math.isfinite(r[key])],
                          float)
        mean[key] = float(np.mean(values)) if values.size else None
        sd[key] = float(np.std(values, ddof=1)) if values.size > 1 else None
    return mean, sd


def batch_summary(cells: list[CellFit]) -> dict:
    """The several-cells JSON: ``cells`` (their summaries), ``mean``, ``sd``, ``n``."""
    rows = [c.summary for c in cells]
    mean, sd = mean_sd(rows)
    return {"cells": rows, "mean": mean, "sd": sd, "n": len(rows)}


def write_csv(rows: list[dict], path: str) -> str:
    """One line per row (scalar fields only: nested dicts are left out); returns the path."""
    columns: list[str] = []
    for row in rows:
        columns += [k for k, v in row.items()
                    if k not in columns and not isinstance(v, (dict, list))]
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})
    return os.path.abspath(path)


def compare_models(paths: list[str], stores, refine_fit: bool = False,
                   max_evaluations: int = 30, omega_bar: float | None = None, cell: int = 0,
                   fps: float = 90.0, log: Callable[[str], None] = lambda *_: None
                   ) -> dict[str, list[CellFit]]:
    """Every cell of ``paths`` fitted with each of :data:`MODELS` (RD against ``stores``)."""
    sweep = load_sweep_modes(stores)
    return {model: fit_cells(paths, model, sweep, refine_fit, max_evaluations, omega_bar,
                             cell, fps, log) for model in MODELS}


def comparison_table(fits: dict[str, list[CellFit]]) -> dict:
    """The comparison JSON: per model mean and sd of R² and n, and per cell each model's R²."""
    models = {}
    for model, cells in fits.items():
        mean, sd = mean_sd([c.summary for c in cells], ("r2",))
        models[model] = {"mean_r2": mean["r2"], "sd_r2": sd["r2"], "n": len(cells)}
    first = next(iter(fits.values()))
    per_cell = [{"file": c.summary["file"],
                 **{model: fits[model][i].summary["r2"] for model in fits}}
                for i, c in enumerate(first)]
    return {"models": models, "cells": per_cell}


def format_comparison(table: dict) -> str:
    """The comparison as a text table (one line per model, then one per cell)."""
    lines = [f"{'model':<18} {'R² mean':>8} {'± sd':>7} {'n':>3}"]
    for model, row in table["models"].items():
        sd = "—" if row["sd_r2"] is None else f"{row['sd_r2']:.3f}"
        lines.append(f"{model:<18} {row['mean_r2']:>8.3f} {sd:>7} {row['n']:>3}")
    lines.append("")
    lines.append(f"{'cell':<40} " + " ".join(f"{m:>17}" for m in table["models"]))
    for row in table["cells"]:
        lines.append(f"{os.path.basename(row['file'])[-40:]:<40} "
                     + " ".join(f"{row[m]:>17.4f}" for m in table["models"]))
    return "\n".join(lines)
