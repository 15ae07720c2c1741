"""``flagella-gym bench rd``: the RD solver against the notebook formulation.

"Ours" is the default integrator (the compiled BDF, which hands sub-resolution transients to
IDA); SUNDIALS IDA throughout is measured alongside.

1. The baseline and both integrators at the notebook's example (μa 2500, μ 100, η 0.14,
   ζ 0.3; 100 τ, 101 points, rtol 1e-6): wall time ratios and R² between the limit cycles'
   fundamental modes.
2. Throughput at the bull-sperm set (τ of simulated time per second), both integrators.
3. A seeded random sample of the paper's sweep grid, 100 τ each, ours and the baseline: how
   many complete, and why the others did not.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import r_squared
from ..analysis.summary import mode_of
from ..baseline.notebook_rd import simulate_rd_baseline
from ..parameters import MotorParams, preset
from ..simulation import SolverOptions, simulate_rd
from ..sweeps.grid import paper_grid

__all__ = ["run_rd_bench"]


def _ours(params: MotorParams, t_end: float, integrator: str = "bdf") -> tuple[float, object]:
    """Integration wall time (the run loop with its outputs, as the baseline reports its own:
    neither counts building the Dataset) and the result."""
    ds = simulate_rd(params, t_end, options=SolverOptions(integrator=integrator))
    return float(ds.attrs["wall_time_s"]), ds


def _motors_in_range(ds, slack: float = 1e-5) -> bool:
    """n± within [0, 1] up to the solver's absolute tolerance scale."""
    return bool(ds["n_plus"].min() >= -slack and ds["n_minus"].min() >= -slack
                and ds["n_plus"].max() <= 1 + slack and ds["n_minus"].max() <= 1 + slack)


def run_rd_bench(sample: int = 10, seed: int = 0, t_end: float = 100.0,
                 baseline_budget_s: float = 60.0, log=print) -> dict:
    """Run the benchmark; returns the JSON-ready report (``log`` prints progress lines)."""
    for integrator in ("bdf", "ida"):     # compile outside the timings
        simulate_rd(preset("notebook"), 1.0, options=SolverOptions(integrator=integrator))
    example = preset("notebook")
    base = simulate_rd_baseline(example, t_end, budget_s=math.inf)
    t_base = float(base.attrs["wall_time_s"])
    t_ours, ours = _ours(example, t_end)
    t_ida, ida = _ours(example, t_end, "ida")

    base_mode = mode_of(base).mode if base.attrs["status"] == "completed" else None

    def r2(ds) -> float:
        return r_squared(base_mode, mode_of(ds).mode) if base_mode is not None else math.nan

    log(f"notebook example: baseline {t_base:.2f} s ({base.attrs['status']}); "
        f"BDF {t_ours:.2f} s, speedup {t_base / t_ours:.2f}x, limit-cycle R2 {r2(ours):.6f}; "
        f"IDA {t_ida:.2f} s, speedup {t_base / t_ida:.2f}x, R2 {r2(ida):.6f}")

    bull = {}
    for integrator in ("bdf", "ida"):
        wall, ds = _ours(preset("bull-sperm"), t_end, integrator)
        bull[integrator] = t_end / wall
        log(f"bull-sperm set, {integrator}: {t_end / wall:.2f} tau/s "
            f"({ds.attrs['solver_steps']} steps)")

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
        log(f"  {grid[int(k)]}: ours {'ok' if ok else 'FAILED ' + row['reason']} in {wall:.1f} s;"
            f" baseline {'ok' if row['baseline_completed'] else 'failed at t=%.2f: %s' % (row['baseline_t_reached'], row['baseline_reason'])}")
    return {
        "speedup": t_base / t_ours, "r2_limit_cycle": r2(ours),
        "speedup_ida": t_base / t_ida, "r2_limit_cycle_ida": r2(ida),
        "baseline_s": t_base, "bdf_s": t_ours, "ida_s": t_ida,
        "bull_sperm_tau_per_s": bull["bdf"], "bull_sperm_tau_per_s_ida": bull["ida"],
        "grid_sample": {"n": len(runs), "completed": sum(r["completed"] for r in runs),
                        "baseline_completed": sum(r["baseline_completed"] for r in runs),
                        "runs": runs},
    }
