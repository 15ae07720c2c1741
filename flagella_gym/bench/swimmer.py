"""``flagella-gym bench swimmer``: cost of chemoEH and decoupled runs relative to RD.

Same run for all three (bull-sperm set, Sp = 1, paper's start, default 60 τ, 101 points,
rtol 1e-6, output every 0.01 τ).  On the default integrator (compiled BDF) the three runs are
repeated in interleaved rounds, and within a round advanced in slices of :data:`SLICE_TAU`
in turn (RD 0–10 τ, chemoEH 0–10 τ, decoupled 0–10 τ, RD 10–20 τ, …; :mod:`.repeats`), so the
three share the machine's drift within the round as well as across rounds.  Each ratio is the
median of the per-round ratios, with its spread (max − min) beside it; one untimed round goes
first (:data:`WARMUP_ROUNDS`, :mod:`.repeats` says why).  A run in slices takes the same steps
as one in a piece (docs/model.md §7.8).  IDA, the reference integrator, is run once per model.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Iterator

import numpy as np
import xarray as xr

from ..analysis.swimming import swimming_measures
from ..models import get_model
from ..parameters import SwimmerParams, preset
from ..simulation import Simulation, SolverOptions, simulate
from .repeats import interleaved_slices, ratio_stats

__all__ = ["run_swimmer_bench"]


MODELS = ("rd", "chemoeh", "decoupled")
#: untimed full rounds before the timed ones
WARMUP_ROUNDS = 1
#: length of one slice of a run in an interleaved round, τ.  Each slice makes its own output
#: Dataset (~15 ms); in 2 τ slices that added 6-15 % to RD's 60 τ, in 10 τ slices ~2 %.
SLICE_TAU = 10.0
#: output interval of the runs, τ
SAVE_EVERY = 0.01


def _params(model: str):
    """The bull-sperm set, at Sp = 1 (the default) for the swimmers."""
    return preset("bull-sperm", swimmer=issubclass(get_model(model).params_type, SwimmerParams))


def _slice_ends(t_end: float, slice_tau: float) -> np.ndarray:
    """End times (τ) of the slices of a run to ``t_end``: every ``slice_tau``, then t_end."""
    ends = np.arange(slice_tau, t_end, slice_tau)
    return np.append(ends[ends < t_end - 1e-9], t_end)


def _joined(pieces: list[xr.Dataset]) -> xr.Dataset:
    """The slices of one run as one Dataset (each slice after the first starts with the
    previous one's last output; the attributes are the last slice's)."""
    ds = xr.concat([pieces[0], *(p.isel(time=slice(1, None)) for p in pieces[1:])], "time",
                   data_vars="minimal", coords="minimal", combine_attrs="override")
    ds.attrs = dict(pieces[-1].attrs)
    return ds


def _case(model: str, t_end: float, options: SolverOptions, results: dict, log,
          slice_tau: float = SLICE_TAU) -> Callable[[], Iterator[float]]:
    """A case for :func:`~.repeats.interleaved_slices`: one run of ``model`` to ``t_end``
    in slices of ``slice_tau``, yielding each slice's wall time (s; the first includes making
    the Simulation); the joined result goes into ``results`` (the last round's)."""
    params = _params(model)
    simulate(model, params, 0.5, options=options)    # compile outside the timings

    def run() -> Iterator[float]:
        start, total, pieces = time.perf_counter(), 0.0, []
        sim = Simulation(model, params, options)
        for t in _slice_ends(t_end, slice_tau):
            pieces.append(sim.run(float(t), SAVE_EVERY))
            wall = time.perf_counter() - start
            total += wall
            yield wall
            if pieces[-1].attrs["status"] != "completed":
                break
            start = time.perf_counter()
        results[model] = _joined(pieces)
        log(f"{options.integrator} {model:>9}: {total:.2f} s for {t_end:g} tau "
            f"({t_end / total:.2f} tau/s), {pieces[-1].attrs['status']}")
    return run


def run_swimmer_bench(t_end: float = 60.0, repeats: int = 5, log=print) -> dict:
    """The three models in ``repeats`` interleaved rounds on BDF, then once each on IDA;
    returns the JSON-ready report (ratios and τ/s are medians over the rounds)."""
    if repeats < 1:
        raise ValueError(f"repeats must be an integer in [1, inf), got {repeats}")
    results: dict = {}
    bdf = SolverOptions(integrator="bdf")
    walls = interleaved_slices({m: _case(m, t_end, bdf, results, log) for m in MODELS},
                               repeats, warmup=WARMUP_ROUNDS)
    ida_options = SolverOptions(integrator="ida")
    ida = {m: sum(_case(m, t_end, ida_options, {}, log, slice_tau=t_end)()) for m in MODELS}
    chemoeh, chemoeh_spread = ratio_stats(walls["chemoeh"], walls["rd"])
    decoupled, decoupled_spread = ratio_stats(walls["decoupled"], walls["rd"])
    median = {m: statistics.median(w) for m, w in walls.items()}
    report = {"chemoeh_over_rd": chemoeh, "chemoeh_over_rd_spread": chemoeh_spread,
              "decoupled_over_rd": decoupled, "decoupled_over_rd_spread": decoupled_spread,
              "repeats": repeats, "warmup_rounds": WARMUP_ROUNDS, "slice_tau": SLICE_TAU,
              "rounds_s": walls,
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
