"""Where the mechanistic swimmers are well posed and affordable over the envs' controls.

Two measurements, both made with the package's own machinery and written to one JSON map
(``flagella-gym wellposedness``; shipped as ``flagella_gym/data/wellposedness.json``, drawn in
``docs/wellposedness.png`` by :func:`flagella_gym.figures.wellposedness_map.plot_map`):

1. **Constant controls** -- a sweep (:mod:`flagella_gym.sweeps`: Dask, resumable) over μa
   (multiples of the base value, :data:`ACTIVITY_FACTORS`), static curvature C ≥ 0
   (:data:`CURVATURES`; −C is the mirror image) and Sp (:data:`SP_FACTORS`, chemoEH only: the
   decoupled beat does not depend on Sp) from the default initial state for
   :data:`CONSTANT_T_END` τ at the env's resolution: status and failure reason, cost (worker
   wall time per τ), whether a beat exists (tip amplitude over the run's second half above
   :data:`BEAT_AMPLITUDE` rad), and chemoEH's decoupling ratio Ĥ (where the decoupled rung
   stops standing for the mechanics, :mod:`flagella_gym.rungs.spans`).
2. **Switching** -- what an env does under random extreme (bang-bang) actions of all three
   kinds at each rung's spans (:func:`stress_spans`) and control interval, for
   :data:`STRESS_TAU` τ of simulated time
   (at least 10 steps; :func:`stress_case`): the fraction of steps that end in a solver
   failure, and steps/s.

Base parameters: the envs' default (bull sperm, Sp = 1).
"""

from __future__ import annotations

import json
import math
import os
import time
from typing import Callable

import numpy as np

from ..parameters import default_swimmer_params
from ..rungs.spans import max_spans
from ..sweeps.dask_driver import run_sweep
from ..sweeps.spec import SweepSpec
from ..sweeps.store import SweepStore

__all__ = ["ACTIVITY_FACTORS", "CURVATURES", "SP_FACTORS", "constant_spec", "constant_map",
           "stress_case", "DEFAULT_SPANS", "stress_spans", "STRESS_INTERVALS", "build_map"]

#: μa / μa_base of the constant-control grid (activity spans up to 4)
ACTIVITY_FACTORS = (0.25, 1 / 3, 0.5, 1.0, 2.0, 3.0, 4.0)
#: static curvature C of the grid (the envs' max_curvature up to 2)
CURVATURES = (0.0, 0.5, 1.0, 1.5, 2.0)
#: Sp / Sp_base of the chemoEH grid (viscosity spans up to 8; 2.5 and 3 bracket the end of the
#: decoupling region at the lowest activity)
SP_FACTORS = (0.125, 0.25, 0.5, 1.0, 2.0, 2.5, 3.0, 5.0, 8.0)
CONSTANT_T_END = 30.0
#: a run beats if the tip's tangent angle swings by more than this (rad) in its second half
BEAT_AMPLITUDE = 0.05
#: the envs' default (activity_span, viscosity_span, max_curvature)
DEFAULT_SPANS = (1.5, 2.0, 0.5)


def stress_spans(model: str) -> tuple[tuple[float, float, float], ...]:
    """(activity_span, viscosity_span, max_curvature) of ``model``'s switching tests: the envs'
    default and the rung's documented maxima (:func:`flagella_gym.rungs.spans.max_spans`)."""
    m = max_spans(model)
    return DEFAULT_SPANS, (m["activity_span"], m["viscosity_span"], m["max_curvature"])


STRESS_INTERVALS = (0.05, 0.5, 5.0)
#: simulated τ per switching test: 1000 steps at 0.05 τ, enough to show a failure rate of 0.1 %
STRESS_TAU = {"decoupled": 50.0, "chemoeh": 50.0}


def _base():
    return default_swimmer_params()


def constant_spec(model: str):
    """The constant-control sweep of ``model`` (a :class:`~flagella_gym.sweeps.SweepSpec`)."""
    base = _base()
    grid = {"mu": (base.mu,), "mu_a": tuple(base.mu_a * f for f in ACTIVITY_FACTORS),
            "eta": (base.eta,), "zeta": (base.zeta,), "curvature": CURVATURES,
            "sp": (tuple(base.sp * f for f in SP_FACTORS) if model == "chemoeh"
                   else (base.sp,))}
    fixed = {k: getattr(base, k) for k in ("f_star", "lam", "head_major", "head_minor",
                                           "flagellum_radius")}
    return SweepSpec(model, CONSTANT_T_END, grid, fixed=fixed, points=51, save_every=0.05)


def constant_map(model: str, store: str, workers: int = 1,
                 log: Callable[[str], None] = print) -> list[dict]:
    """Run (or resume) the constant-control sweep of ``model`` into ``store``; one row per
    grid point: mu_a, curvature, sp, status, failure_reason, t_reached (τ), cost_s_per_tau,
    beats, tip_amplitude (rad), beat_frequency (1/τ), decoupling_ratio (Ĥ, chemoEH; None
    where the run does not beat or has no N)."""
    run_sweep(constant_spec(model), store, workers=workers, progress=False, log=log)
    rows = []
    for r in SweepStore(store).records():
        m = r.get("measures") or {}
        amplitude = m.get("tip_amplitude")
        amplitude = float(amplitude) if amplitude is not None else math.nan
        reached = float(r.get("t_reached") or 0.0)
        beats = bool(math.isfinite(amplitude) and amplitude > BEAT_AMPLITUDE)
        rows.append({"mu_a": r["mu_a"], "curvature": r["curvature"], "sp": r["sp"],
                     "status": r["status"], "failure_reason": r.get("failure_reason", ""),
                     "t_reached": reached,
                     "cost_s_per_tau": r["wall_time_s"] / reached if reached else math.inf,
                     "beats": beats,
                     "tip_amplitude": amplitude,
                     "beat_frequency": m.get("beat_frequency"),
                     "decoupling_ratio": (_finite((m.get("swimming") or {})
                                                  .get("decoupling_ratio")) if beats else None)})
    return sorted(rows, key=lambda row: (row["sp"], row["curvature"], row["mu_a"]))


def _finite(value) -> float | None:
    """``value`` as a float, None if missing or not finite (JSON has no NaN)."""
    return float(value) if value is not None and math.isfinite(float(value)) else None


def stress_case(model: str, spans: tuple[float, float, float], interval: float,
                seed: int = 0, tau: float = 50.0, min_steps: int = 10) -> dict:
    """Random extreme actions (each of activity, viscosity, asymmetry at ±1, redrawn every
    step) on Chemotaxis-v0 of ``model`` at ``spans`` = (activity_span, viscosity_span,
    max_curvature), ``interval`` τ per step, for ``tau`` τ (at least ``min_steps`` steps);
    episodes restart when they end
    (a failure ends one).  Returns steps, failures, failure_rate, steps_per_s,
    ramped_switches (switches the solver made only ramped,
    :mod:`~flagella_gym.simulation.control_ramp`)
    and the reasons seen."""
    import gymnasium as gym
    activity_span, viscosity_span, max_curvature = spans
    env = gym.make("flagella_gym/Chemotaxis-v0", model=model, control_interval=interval,
                   actions=("activity", "viscosity", "asymmetry"), max_time=1e6,
                   domain_radius=1e6, activity_span=activity_span,
                   viscosity_span=viscosity_span, max_curvature=max_curvature)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    steps = max(min_steps, round(tau / interval))
    failures, reasons = 0, set()
    ramped = ramped_before = 0    # switches ramped (control_ramp), counted per episode
    start = time.perf_counter()
    for a in rng.choice([-1.0, 1.0], size=(steps, 3)):
        obs, _, terminated, truncated, info = env.step(a.astype(np.float32))
        if not np.all(np.isfinite(obs)) or not env.observation_space.contains(obs):
            raise AssertionError(f"observation outside the space at {model} {spans}")
        if info["solver_failed"]:
            failures += 1
            reasons.add(info.get("failure_reason", "")[:80])
        ramped_now = info["solver"].get("ramped_switches", 0)
        ramped, ramped_before = ramped + ramped_now - ramped_before, ramped_now
        if terminated or truncated:
            env.reset()
            ramped_before = 0
    wall = time.perf_counter() - start
    return {"model": model, "activity_span": activity_span, "viscosity_span": viscosity_span,
            "max_curvature": max_curvature, "interval": interval, "steps": steps,
            "failures": failures, "failure_rate": failures / steps, "steps_per_s": steps / wall,
            "ramped_switches": ramped, "reasons": sorted(reasons)}


def _stress_all(folder: str, models: tuple[str, ...], log: Callable[[str], None]) -> list[dict]:
    """Every stress case, one JSON file each in ``folder`` (a rerun skips finished ones)."""
    os.makedirs(folder, exist_ok=True)
    out = []
    for model in models:
        for spans in stress_spans(model):
            for interval in STRESS_INTERVALS:
                tau = STRESS_TAU[model]
                name = (f"{model}-{spans[0]:g}-{spans[1]:g}-{spans[2]:g}-{interval:g}"
                        f"-{tau:g}.json")
                path = os.path.join(folder, name)
                if not os.path.exists(path):
                    case = stress_case(model, spans, interval, tau=tau)
                    tmp = path + ".tmp"
                    with open(tmp, "w") as f:
                        json.dump(case, f)
                    os.replace(tmp, path)
                with open(path) as f:
                    case = json.load(f)
                log(f"{model} spans {spans} interval {interval:g}: {case['failures']}/"
                    f"{case['steps']} failures, {case['steps_per_s']:.1f} steps/s")
                out.append(case)
    return out


def build_map(store: str, models: tuple[str, ...] = ("decoupled", "chemoeh"),
              workers: int = 1, log: Callable[[str], None] = print) -> dict:
    """Both measurements for ``models`` under ``store`` (resumable): the map's JSON data."""
    base = _base()
    out = {"base": {"mu_a": base.mu_a, "sp": base.sp, "preset": "bull-sperm"},
           "constant_t_end": CONSTANT_T_END, "beat_amplitude": BEAT_AMPLITUDE,
           "stress_tau": STRESS_TAU, "constant": {}, "stress": {}}
    for model in models:
        out["constant"][model] = constant_map(model, os.path.join(store, model), workers, log)
    stress = _stress_all(os.path.join(store, "stress"), models, log)
    for model in models:
        out["stress"][model] = [c for c in stress if c["model"] == model]
    return out
