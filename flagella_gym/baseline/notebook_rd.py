"""The RD model in the reference notebook's formulation, as a benchmark baseline.

The notebook solves the moment balance for γ_t explicitly and integrates the resulting ODE
(γ, n+, n−) with scipy's BDF and a sparse Jacobian pattern; n± are clipped at zero inside the
right-hand side.  Same discretisation and start as :mod:`flagella_gym.physics.rd_dae` (mirror
tip node, paper's Gaussian), so the two limit cycles can be compared directly.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy.sparse as sp
import xarray as xr
from scipy.integrate import solve_ivp

from ..parameters import MotorParams
from ..physics import rd_dae
from ..physics.motors import motor_rates_array
from ..simulation.results import make_dataset

__all__ = ["simulate_rd_baseline"]


class _BudgetExceeded(RuntimeError):
    pass


def _second_difference(m: int) -> sp.csr_matrix:
    """γ_ss operator (m × m) with the mirror tip; row 0 unused (base condition)."""
    h = 1.0 / (m - 1)
    main = np.full(m, -2.0)
    upper = np.ones(m - 1)
    lower = np.ones(m - 1)
    lower[-1] = 2.0  # mirror node: γ_m = γ_{m-2}
    d = sp.diags([lower, main, upper], [-1, 0, 1], format="lil") / h**2
    d[0, :] = 0.0
    return d.tocsr()


def simulate_rd_baseline(params: MotorParams, t_end: float = 100.0, *, points: int = 101,
                         save_every: float = 0.05, rtol: float = 1e-6, atol: float = 1e-8,
                         budget_s: float = math.inf) -> xr.Dataset:
    """Run the notebook formulation; a failure (or exceeding ``budget_s``) is recorded, not raised."""
    m = points
    s = np.linspace(0.0, 1.0, m)
    d2 = _second_difference(m)
    curvature_term = np.zeros(m)
    curvature_term[-1] = 2.0 * params.curvature * (m - 1)  # mirror node carries γ_s(1) = C
    y0, _ = rd_dae.initial_state(params, m)
    fields0 = rd_dae.unpack(y0)
    u0 = np.concatenate([fields0["gamma"], fields0["n_plus"], fields0["n_minus"]])
    start = _time.perf_counter()

    def rhs(_t: float, u: np.ndarray) -> np.ndarray:
        if _time.perf_counter() - start > budget_s:
            raise _BudgetExceeded(f"wall-clock budget of {budget_s:g} s exceeded")
        g = u[:m]
        n_plus = np.maximum(u[m:2 * m], 0.0)
        n_minus = np.maximum(u[2 * m:], 0.0)
        drive = d2 @ g + curvature_term - params.mu * (g - params.curvature * s) \
            + params.mu_a * (n_minus - n_plus)
        rate = drive / (params.mu_a * params.zeta * (n_plus + n_minus) + params.lam)
        rate[0] = -g[0]
        dp, dm = motor_rates_array(n_plus, n_minus, rate, params.eta, params.f_star,
                                   params.zeta, params.feedback)
        return np.concatenate([rate, dp, dm])

    block = (d2 + sp.eye(m)).astype(bool).astype(float)
    eye = sp.eye(m)
    sparsity = sp.bmat([[block, eye, eye], [block, eye, eye], [block, eye, eye]])
    t_eval = np.arange(0.0, t_end + 0.5 * save_every, save_every)
    reason = ""
    try:
        sol = solve_ivp(rhs, (0.0, t_end), u0, method="BDF", t_eval=t_eval, rtol=rtol,
                        atol=atol, jac_sparsity=sparsity)
        times, u = sol.t, sol.y.T
        if not sol.success:
            reason = str(sol.message)
    except (_BudgetExceeded, FloatingPointError, ValueError) as exc:
        times, u, reason = np.array([0.0]), u0[None, :], str(exc)
    if reason == "" and not np.all(np.isfinite(u)):
        reason = "non-finite state"
    wall = _time.perf_counter() - start
    fields = {"gamma": u[:, :m], "n_plus": u[:, m:2 * m], "n_minus": u[:, 2 * m:]}
    attrs = {"model": "rd-notebook-baseline", **params.as_dict(), "points": m, "rtol": rtol,
             "t_end": t_end, "status": "failed" if reason else "completed",
             "failure_reason": reason, "failure_time": float(times[-1]) if reason else math.nan,
             "wall_time_s": wall}
    return make_dataset(times, s, fields, attrs)
