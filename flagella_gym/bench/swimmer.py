"""``flagella-gym bench swimmer``: cost of chemoEH and decoupled runs relative to RD.

Same run for all three (bull-sperm set, Sp = 1, paper's start, default 60 τ, 101 points,
rtol 1e-6, output every 0.01 τ); ratios of wall times measured in this process, for the
default integrator (compiled BDF) and for IDA throughout.
"""

from __future__ import annotations

import time

from ..analysis.swimming import swimming_measures
from ..models import get_model
from ..parameters import SwimmerParams, preset
from ..simulation import SolverOptions, simulate

__all__ = ["run_swimmer_bench"]


MODELS = ("rd", "chemoeh", "decoupled")


def _walls(t_end: float, integrator: str, log) -> tuple[dict, dict]:
    options = SolverOptions(integrator=integrator)
    walls, results = {}, {}
    for model in MODELS:
        # bull sperm, at Sp = 1 (the default) for the swimmers
        params = preset("bull-sperm",
                        swimmer=issubclass(get_model(model).params_type, SwimmerParams))
        simulate(model, params, 0.5, options=options)  # compile outside the timings
        start = time.perf_counter()
        results[model] = simulate(model, params, t_end, options=options)
        walls[model] = time.perf_counter() - start
        log(f"{integrator} {model:>9}: {walls[model]:.2f} s for {t_end:g} tau "
            f"({t_end / walls[model]:.2f} tau/s), {results[model].attrs['status']}")
    return walls, results


def run_swimmer_bench(t_end: float = 60.0, log=print) -> dict:
    """Run the three models once each per integrator; returns the JSON-ready report."""
    walls, results = _walls(t_end, "bdf", log)
    ida, _ = _walls(t_end, "ida", log)
    report = {"chemoeh_over_rd": walls["chemoeh"] / walls["rd"],
              "decoupled_over_rd": walls["decoupled"] / walls["rd"],
              **{f"{m}_tau_per_s": t_end / w for m, w in walls.items()},
              **{f"{m}_s": w for m, w in walls.items()},
              "ida": {"chemoeh_over_rd": ida["chemoeh"] / ida["rd"],
                      "decoupled_over_rd": ida["decoupled"] / ida["rd"],
                      **{f"{m}_tau_per_s": t_end / w for m, w in ida.items()}},
              "bdf_speedup_over_ida": {m: ida[m] / walls[m] for m in MODELS}}
    for model in ("chemoeh", "decoupled"):
        m = swimming_measures(results[model])
        report[f"{model}_head_velocity"] = m["head_velocity"]
    return report
