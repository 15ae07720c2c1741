"""Fit the RD model to a measured beat: rank a sweep by R², then refine continuously.

The comparison is the paper's: the fundamental Fourier mode of the data's tangent angle against
that of the model's shear angle γ (= tangent angle in the head frame), R² with the best
phase alignment (:func:`.modes.r_squared`).  Time units drop out: the mode shapes are compared,
and the fit gives τ in seconds as ω_model / ω_data.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize

from ..analysis.modes import r_squared
from ..analysis.summary import mode_of
from ..analysis.waveforms import ModeData
from ..parameters import MotorParams
from ..physics.stability import bifurcation_parameter
from ..simulation import SolverOptions, simulate_rd
from ..sweeps.store import SweepStore

__all__ = ["FitResult", "RunSettings", "SweepModes", "load_sweep_modes", "rank_sweep", "refine",
           "fit"]


@dataclass
class FitResult:
    """Best parameters, their R², ε = μa/μa_crit − 1 and τ (s, if the data's ω is known);
    ``ranking`` holds the top grid points (run_id, R², parameters)."""

    params: dict
    r2: float
    epsilon: float
    tau_seconds: float
    model_mode: np.ndarray
    s: np.ndarray
    grid_best: dict
    ranking: list[dict] = field(default_factory=list)
    evaluations: int = 0


@dataclass(frozen=True)
class SweepModes:
    """The fundamental modes of the completed runs of one or several RD sweep stores, read
    once (a batch fit ranks every cell against them): ``entries`` hold run_id, store (path),
    the run's parameters, omega, and the arrays ``s``, ``mode``."""

    entries: tuple[dict, ...]
    stores: tuple[str, ...]


def load_sweep_modes(stores) -> SweepModes:
    """Read the modes of ``stores`` (a :class:`SweepStore`, a path, or a list of either)."""
    if isinstance(stores, SweepModes):
        return stores
    if isinstance(stores, (str, SweepStore)):
        stores = [stores]
    entries, paths = [], []
    for store in stores:
        if isinstance(store, str):
            if not os.path.isdir(os.path.join(store, "records")):
                raise ValueError(f"sweep: no sweep store at {store!r} (run `flagella-gym sweep`)")
            store = SweepStore(store)
        paths.append(store.path)
        for record in store.records():
            if record.get("status") != "completed" or record.get("model", "rd") != "rd":
                continue
            try:
                m = store.mode(record["run_id"])
            except FileNotFoundError:  # no beat at this grid point
                continue
            entries.append({"run_id": record["run_id"], "store": store.path,
                            "omega": float(m["omega"]), "s": m["s"], "mode": m["mode"],
                            **{k: record[k] for k in _PARAM_KEYS if k in record}})
    if not entries:
        raise ValueError(f"sweep: no completed RD run with a beat in {paths}")
    return SweepModes(tuple(entries), tuple(paths))


_PARAM_KEYS = ("mu", "mu_a", "eta", "zeta", "f_star")


def rank_sweep(data: ModeData, store, top: int = 10) -> list[dict]:
    """Completed runs of the RD sweep(s) ``store`` (see :func:`load_sweep_modes`) sorted by R²
    (best first): dicts with run_id, store, r2, mu, mu_a, eta, zeta, omega."""
    sweep = load_sweep_modes(store)
    on_grid: dict[bytes, np.ndarray] = {}   # the data interpolated once per arclength grid
    ranked = []
    for e in sweep.entries:
        key = e["s"].tobytes()
        if key not in on_grid:
            on_grid[key] = data.on(e["s"])
        ranked.append({"run_id": e["run_id"], "store": e["store"],
                       "r2": r_squared(on_grid[key], e["mode"]), "omega": e["omega"],
                       **{k: e[k] for k in _PARAM_KEYS if k in e}})
    ranked.sort(key=lambda r: -r["r2"])
    return ranked[:top]


@dataclass(frozen=True)
class RunSettings:
    """How the sweep's runs were simulated (refinement repeats it exactly)."""

    t_end: float
    points: int
    rtol: float = 1e-6
    save_every: float = 0.01


def _model_mode(params: MotorParams, run: RunSettings) -> tuple[np.ndarray, float]:
    ds = simulate_rd(params, run.t_end, options=SolverOptions(points=run.points, rtol=run.rtol),
                     save_every=run.save_every)
    if ds.attrs["status"] != "completed":
        raise ValueError(ds.attrs.get("failure_reason", "failed"))
    fm = mode_of(ds)
    return fm.mode, fm.omega


def refine(data: ModeData, start: dict, run: RunSettings, max_evaluations: int = 30,
           log: Callable[[str], None] = lambda *_: None) -> tuple[dict, float, int]:
    """Nelder–Mead over (log μa, η, ζ) at fixed μ from ``start``; returns the best parameters
    seen (never worse than ``start``'s own simulation), their R² and the evaluation count."""
    target = data.on(np.linspace(0.0, 1.0, run.points))
    best: dict = {"r2": -math.inf}
    count = 0

    def objective(x: np.ndarray) -> float:
        nonlocal count
        mu_a, eta, zeta = math.exp(float(x[0])), float(x[1]), float(x[2])
        try:
            params = MotorParams(mu=start["mu"], mu_a=mu_a, eta=eta, zeta=zeta,
                                 f_star=start.get("f_star", 2.0))
            mode, omega = _model_mode(params, run)
            value = r_squared(target, mode)
        except ValueError:  # outside the valid range, or no beat there
            return 1e3
        count += 1
        if value > best["r2"]:
            best.update(r2=value, mu=start["mu"], mu_a=mu_a, eta=eta, zeta=zeta, omega=omega,
                        mode=mode)
        log(f"  refine {count}: μa {mu_a:.0f} η {eta:.4f} ζ {zeta:.4f} → R² {value:.4f}")
        return 1.0 - value

    x0 = np.array([math.log(start["mu_a"]), start["eta"], start["zeta"]])
    simplex = np.array([x0, x0 + [0.05, 0, 0], x0 + [0, 0.02, 0], x0 + [0, 0, 0.05]])
    minimize(objective, x0, method="Nelder-Mead",
             options={"initial_simplex": simplex, "maxfev": max_evaluations,
                      "xatol": 1e-3, "fatol": 1e-5})
    return best, best["r2"], count


def fit(data: ModeData, store, refine_fit: bool = False, max_evaluations: int = 30,
        log: Callable[[str], None] = print) -> FitResult:
    """Rank the sweep(s) in ``store`` (one store, several, or preloaded :class:`SweepModes`:
    the best over all is taken) against ``data``; optionally refine from the best point at its
    μ, with at most ``max_evaluations`` simulations, keeping the grid point if none is better."""
    if not isinstance(max_evaluations, int) or max_evaluations < 1:
        raise ValueError(f"max_evaluations must be an integer in [1, inf), got "
                         f"{max_evaluations!r}")
    sweep = load_sweep_modes(store)
    ranking = rank_sweep(data, sweep)
    best = ranking[0]
    best_store = SweepStore(best["store"])
    record = best_store.record(best["run_id"])
    run = RunSettings(float(record["t_end"]), int(record["points"]),
                      float(record.get("rtol", 1e-6)), float(record.get("save_every", 0.01)))
    mode = best_store.mode(best["run_id"])
    chosen = {"params": {k: best[k] for k in ("mu", "mu_a", "eta", "zeta") if k in best},
              "r2": best["r2"], "mode": mode["mode"], "omega": best["omega"]}
    evaluations = 0
    log(f"grid best: {chosen['params']} R² {best['r2']:.4f}")
    if refine_fit:
        refined, r2, evaluations = refine(data, best, run, max_evaluations, log)
        if r2 >= best["r2"]:
            chosen = {"params": {k: refined[k] for k in ("mu", "mu_a", "eta", "zeta")},
                      "r2": r2, "mode": refined["mode"], "omega": refined["omega"]}
    params = MotorParams(**chosen["params"], f_star=best.get("f_star", 2.0))
    tau = chosen["omega"] / data.omega if math.isfinite(data.omega) else math.nan
    return FitResult(params=chosen["params"], r2=float(chosen["r2"]),
                     epsilon=float(bifurcation_parameter(params)), tau_seconds=float(tau),
                     model_mode=np.asarray(chosen["mode"]), s=np.linspace(0, 1, run.points),
                     grid_best=best, ranking=ranking, evaluations=evaluations)
