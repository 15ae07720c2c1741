"""Building a surrogate: the decoupled switch data into a sweep store (Dask, resumable), the
flow map fitted to its training sequences, then scored on the held-back ones.

    flagella-gym surrogate-build --store STORE --out FILE      # (--ship: into the package)
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..simulation.limit_cycle import limit_cycle
from .spec import SurrogateSpec
from .switch_data import generate_switch_data, load_sequences
from .swimmers import SurrogateSwimmers
from .training import train_surrogate
from .weights import SurrogateWeights

__all__ = ["build_surrogate", "validation_errors"]


def validation_errors(weights: SurrogateWeights, sequences: list[dict]) -> dict:
    """The surrogate against held-back ``sequences`` from their own start states: end error of
    the lab-frame base position over the path length (base positions at every 2 τ), end
    heading error (rad), and the RMS error of γ (rad) after 5 τ; medians and worst."""
    step = weights.spec.step
    pos, head, gam = [], [], []
    for s in sequences:
        n = len(s["u"])
        sw = SurrogateSwimmers(weights, 1)
        sw.z[0] = ((s["y"][0] - weights.mean) / weights.scale) @ weights.basis.T
        sw.pose[0] = s["pose"][0]
        params = weights.spec.params
        early = round(5.0 / step)
        for j in range(n):
            a, c = s["u"][j]
            controls = np.array([[params.mu_a * weights.spec.activity_span ** float(a),
                                  params.sp, weights.spec.max_curvature * float(c)]])
            sw.step(controls, step)
            if j + 1 == early:
                g = sw.fields(np.arange(weights.spec.points))["gamma"][0]
                gam.append(float(np.sqrt(np.mean((g - s["y"][early, 0::3]) ** 2))))
        every = max(1, round(2.0 / step))
        path = float(np.sum(np.hypot(*np.diff(s["pose"][::every, :2], axis=0).T)))
        pos.append(float(np.hypot(*(sw.pose[0, :2] - s["pose"][-1, :2]))) / path)
        head.append(abs(float(sw.pose[0, 2] - s["pose"][-1, 2])))
    return {"sequences": len(sequences), "median_path_rel_err": float(np.median(pos)),
            "worst_path_rel_err": float(np.max(pos)), "median_heading_err": float(np.median(head)),
            "worst_heading_err": float(np.max(head)), "median_gamma_rms_5tau": float(np.median(gam))}


def build_surrogate(spec: SurrogateSpec, store_path: str, out: str, *,
                    scheduler: str | None = None, workers: int = 1,
                    log: Callable[[str], None] = print) -> dict:
    """Generate what the store lacks, train, score on the held-back sequences, save to
    ``out``; a summary (raises RuntimeError if any sequence failed)."""
    data = generate_switch_data(spec, store_path, scheduler=scheduler, workers=workers, log=log)
    if data["failed"]:
        raise RuntimeError(f"surrogate data: {data['failed']} sequences failed: "
                           f"{data['failures']}")
    start = time.perf_counter()
    cycle = limit_cycle("decoupled", spec.params, spec.options())
    starts = np.array([np.asarray(s.y) for s in cycle.snapshots])
    weights = train_surrogate(spec, load_sequences(spec, store_path, spec.training_seeds()),
                              starts, log=log)
    train_s = time.perf_counter() - start
    weights.save(out)
    score = validation_errors(weights, load_sequences(spec, store_path, spec.validation_seeds()))
    log(f"held-back sequences: median end error {score['median_path_rel_err']:.3f} of the "
        f"path, heading {score['median_heading_err']:.3f} rad")
    return {"out": out, "key": spec.key(), "data": data, "train_s": train_s,
            "left_out_variance": weights.left_out, "validation": score}
