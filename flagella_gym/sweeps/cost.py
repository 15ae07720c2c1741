"""Expected worker time of a sweep run, for scheduling the costliest first.

A sweep's runs differ 100-fold in cost: a run below the beat's onset relaxes to rest in a few
hundred steps, while a beating run at μ = 100 and low η resolves a motor front every fraction of
a period, at several times the mean cost.  Dask hands
runs to workers in priority order, so submitting the expensive ones first (longest processing
time first) keeps one of them from starting last and setting the sweep's wall time alone.

The estimate only orders runs -- it changes no run, id or result -- so it need not be accurate,
only rank well:

* below the linear-stability onset (:func:`~flagella_gym.physics.stability.critical_activity`,
  ε = μa/μa_crit − 1 ≤ 0) a run does not beat and is cheap (it predicted beating for all of 60
  sampled grid runs);
* above it, log cost ≈ 0.46 ln μ + 0.10 ln ε − 0.69 ln η − 0.69 ζ, a least-squares fit to the
  worker times of the 38 beating runs of that sample (RD, 101 points, 100 τ; Spearman rank
  correlation with the measured times 0.88 over all 60 runs).
"""

from __future__ import annotations

import math

from ..physics.stability import critical_activity
from .spec import Run

__all__ = ["expected_cost"]

#: Worker seconds of a run that does not beat (RD, 100 τ, 101 points, measured 0.07–0.4 s).
_QUIESCENT_S = 0.1
#: Coefficients of the log-linear fit for beating runs: constant, ln μ, ln ε, ln η, ζ.
_FIT = (-2.198, 0.458, 0.101, -0.690, -0.693)


def expected_cost(run: Run) -> float:
    """Expected worker time of ``run`` in seconds at the paper's 100 τ (RD, 101 points),
    scaled by its ``t_end``/100; a ranking, not a prediction (see the module docstring).
    Runs whose parameters the stability formulas do not cover get the largest estimate."""
    try:
        p = run.parameters()
        mu, eta, zeta = p.mu, p.eta, p.zeta
        epsilon = p.mu_a / critical_activity(mu, eta, zeta, p.f_star) - 1.0
    except (TypeError, ValueError, ArithmeticError):
        return math.inf
    scale = run.t_end / 100.0
    if epsilon <= 0.0:
        return _QUIESCENT_S * scale
    c0, c_mu, c_eps, c_eta, c_zeta = _FIT
    return math.exp(c0 + c_mu * math.log(mu) + c_eps * math.log(epsilon)
                    + c_eta * math.log(eta) + c_zeta * zeta) * scale
