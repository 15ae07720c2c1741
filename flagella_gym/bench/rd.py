"""``flagella-gym bench rd``: the IDA RD solver against the notebook formulation.

1. Both solvers at the notebook's example (μa 2500, μ 100, η 0.14, ζ 0.3; 100 τ, 101 points,
   rtol 1e-6): wall time ratio and R² between the two limit cycles' fundamental modes.
2. Throughput of the IDA solver at the bull-sperm set (τ of simulated time per second).
3. A seeded random sample of the paper's sweep grid, 100 τ each, both solvers: how many
   complete, and why the others did not.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..analysis import r_squared
from ..analysis.summary import mode_of
from ..baseline.notebook_rd import simulate_rd_baseline
from ..parameters import MotorParams, preset
from ..simulation import simulate_rd
from ..sweep_grid import paper_grid

__all__ = ["run_rd_bench"]


def _ours(params: MotorParams, t_end: float) -> tuple[float, object]:
    start = time.perf_counter()
    ds = simulate_rd(params, t_end)
    return time.perf_counter() - start, ds


def _motors_in_range(ds, slack: float = 1e-5) -> bool:
    """n± within [0, 1] up to the solver's absolute tolerance scale."""
    return bool(ds["n_plus"].min() >= -slack and ds["n_minus"].min() >= -slack
                and ds["n_plus"].max() <= 1 + slack and ds["n_minus"].max() <= 1 + slack)


def run_rd_bench(sample: int = 10, seed: int = 0, t_end: float = 100.0,
                 baseline_budget_s: float = 60.0, log=print) -> dict:
    """Run the benchmark; returns the JSON-ready report (``log`` prints progress lines)."""
    simulate_rd(preset("notebook"), 1.0)  # compile the residual outside the timings
    example = preset("notebook")
    base = simulate_rd_baseline(example, t_end, budget_s=math.inf)
    t_ours, ours = _ours(example, t_end)
    t_base = float(base.attrs["wall_time_s"])
    r2 = r_squared(mode_of(base).mode, mode_of(ours).mode) \
        if base.attrs["status"] == "completed" else math.nan
    log(f"notebook example: baseline {t_base:.2f} s ({base.attrs['status']}), "
        f"IDA {t_ours:.2f} s, speedup {t_base / t_ours:.2f}x, limit-cycle R2 {r2:.6f}")

    t_bull, bull = _ours(preset("bull-sperm"), t_end)
    log(f"bull-sperm set: {t_end / t_bull:.2f} tau/s ({bull.attrs['solver_steps']} steps)")

    grid = paper_grid()
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(grid), size=min(sample, len(grid)), replace=False)
    runs = []
    for k in picks:
        params = MotorParams(**grid[int(k)])
        wall, ds = _ours(params, t_end)
        b = simulate_rd_baseline(params, t_end, budget_s=baseline_budget_s)
        ok = ds.attrs["status"] == "completed" and _motors_in_range(ds)
        row = {**grid[int(k)], "completed": ok, "wall_s": round(wall, 3),
               "reason": ds.attrs["failure_reason"] or ("" if ok else "n out of [0, 1]"),
               "baseline_completed": b.attrs["status"] == "completed",
               "baseline_reason": b.attrs["failure_reason"],
               "baseline_t_reached": float(b["time"].values[-1])}
        runs.append(row)
        log(f"  {grid[int(k)]}: IDA {'ok' if ok else 'FAILED ' + row['reason']} in {wall:.1f} s;"
            f" baseline {'ok' if row['baseline_completed'] else 'failed at t=%.2f: %s' % (row['baseline_t_reached'], row['baseline_reason'])}")
    return {
        "speedup": t_base / t_ours, "r2_limit_cycle": r2,
        "baseline_s": t_base, "ida_s": t_ours,
        "bull_sperm_tau_per_s": t_end / t_bull,
        "grid_sample": {"n": len(runs), "completed": sum(r["completed"] for r in runs),
                        "baseline_completed": sum(r["baseline_completed"] for r in runs),
                        "runs": runs},
    }
