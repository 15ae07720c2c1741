"""``flagella-gym bench swimmer``: cost of chemoEH and decoupled runs relative to RD.

Same run for all three (bull-sperm set, Sp = 1, paper's start, default 60 τ, 101 points,
rtol 1e-6, output every 0.01 τ).  On the default integrator (compiled BDF) the three runs are
repeated in interleaved rounds (RD, chemoEH, decoupled, RD, …; :mod:`.repeats`): each ratio
is the median of the per-round ratios, with its spread (max − min) beside it, so drift on a
shared machine shows instead of deciding the figure; one untimed round goes first
(:data:`WARMUP_ROUNDS`, :mod:`.repeats` says why).  IDA, the reference integrator, is run
once per model.
"""

from __future__ import annotations

import statistics
import time

from ..analysis.swimming import swimming_measures
from ..models import get_model
from ..parameters import SwimmerParams, preset
from ..simulation import SolverOptions, simulate
from .repeats import interleaved, ratio_stats

__all__ = ["run_swimmer_bench"]


MODELS = ("rd", "chemoeh", "decoupled")
#: untimed full rounds before the timed ones
WARMUP_ROUNDS = 1


def _params(model: str):
    """The bull-sperm set, at Sp = 1 (the default) for the swimmers."""
    return preset("bull-sperm", swimmer=issubclass(get_model(model).params_type, SwimmerParams))


def _case(model: str, t_end: float, options: SolverOptions, results: dict, log):
    """A timed case for :func:`~.repeats.interleaved`: one run of ``model``; its result is
    kept in ``results`` (the last round's)."""
    params = _params(model)
    simulate(model, params, 0.5, options=options)    # compile outside the timings

    def run() -> float:
        start = time.perf_counter()
        results[model] = simulate(model, params, t_end, options=options)
        wall = time.perf_counter() - start
        log(f"{options.integrator} {model:>9}: {wall:.2f} s for {t_end:g} tau "
            f"({t_end / wall:.2f} tau/s), {results[model].attrs['status']}")
        return wall
    return run


def run_swimmer_bench(t_end: float = 60.0, repeats: int = 5, log=print) -> dict:
    """The three models in ``repeats`` interleaved rounds on BDF, then once each on IDA;
    returns the JSON-ready report (ratios and τ/s are medians over the rounds)."""
    if repeats < 1:
        raise ValueError(f"repeats must be an integer in [1, inf), got {repeats}")
    results: dict = {}
    bdf = SolverOptions(integrator="bdf")
    walls = interleaved({m: _case(m, t_end, bdf, results, log) for m in MODELS}, repeats,
                        warmup=WARMUP_ROUNDS)
    ida_options = SolverOptions(integrator="ida")
    ida = {m: _case(m, t_end, ida_options, {}, log)() for m in MODELS}
    chemoeh, chemoeh_spread = ratio_stats(walls["chemoeh"], walls["rd"])
    decoupled, decoupled_spread = ratio_stats(walls["decoupled"], walls["rd"])
    median = {m: statistics.median(w) for m, w in walls.items()}
    report = {"chemoeh_over_rd": chemoeh, "chemoeh_over_rd_spread": chemoeh_spread,
              "decoupled_over_rd": decoupled, "decoupled_over_rd_spread": decoupled_spread,
              "repeats": repeats, "warmup_rounds": WARMUP_ROUNDS, "rounds_s": walls,
              **{f"{m}_tau_per_s": statistics.median([t_end / w for w in walls[m]])
                 for m in MODELS},
              **{f"{m}_s": median[m] for m in MODELS},
              "ida": {"chemoeh_over_rd": ida["chemoeh"] / ida["rd"],
                      "decoupled_over_rd": ida["decoupled"] / ida["rd"],
                      **{f"{m}_tau_per_s": t_end / w for m, w in ida.items()}},
              "bdf_speedup_over_ida": {m: ida[m] / median[m] for m in MODELS}}
    for model in ("chemoeh", "decoupled"):
        m = swimming_measures(results[model])
        report[f"{model}_head_velocity"] = m["head_velocity"]
    log(f"chemoEH / RD {chemoeh:.2f} (spread {chemoeh_spread:.2f}), decoupled / RD "
        f"{decoupled:.2f} (spread {decoupled_spread:.2f}) over {repeats} rounds")
    return report
