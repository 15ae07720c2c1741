"""``flagella-gym bench swimmer``: cost of chemoEH and decoupled runs relative to RD.

Same run for all three (bull-sperm set, Sp = 1, paper's start, default 60 τ, 101 points,
rtol 1e-6, output every 0.01 τ); ratios of wall times measured in this process.
"""

from __future__ import annotations

import time

from ..analysis.swimming import swimming_measures
from ..parameters import SwimmerParams, preset
from ..simulation import simulate

__all__ = ["run_swimmer_bench"]


def run_swimmer_bench(t_end: float = 60.0, log=print) -> dict:
    """Run the three models once each; returns the JSON-ready report."""
    motor = preset("bull-sperm")
    swimmer = SwimmerParams(**motor.as_dict(), sp=1.0)
    for model, params in (("rd", motor), ("chemoeh", swimmer), ("decoupled", swimmer)):
        simulate(model, params, 0.5)  # compile outside the timings
    walls, results = {}, {}
    for model, params in (("rd", motor), ("chemoeh", swimmer), ("decoupled", swimmer)):
        start = time.perf_counter()
        results[model] = simulate(model, params, t_end)
        walls[model] = time.perf_counter() - start
        log(f"{model:>9}: {walls[model]:.2f} s for {t_end:g} tau "
            f"({t_end / walls[model]:.2f} tau/s), {results[model].attrs['status']}")
    report = {"chemoeh_over_rd": walls["chemoeh"] / walls["rd"],
              "decoupled_over_rd": walls["decoupled"] / walls["rd"],
              **{f"{m}_tau_per_s": t_end / w for m, w in walls.items()},
              **{f"{m}_s": w for m, w in walls.items()}}
    for model in ("chemoeh", "decoupled"):
        m = swimming_measures(results[model])
        report[f"{model}_head_velocity"] = m["head_velocity"]
    return report
