"""The paper's sweep grid: 25·13·10 runs at μ = 10 and 17·13·10 at μ = 100 (μa × η × ζ;
the presets ``paper-mu10`` and ``paper-mu100`` of :func:`~.spec.load_spec`)."""

from __future__ import annotations

import numpy as np

__all__ = ["paper_grid", "PAPER_PRESETS", "ETA", "ZETA"]

#: the grid's η and ζ (the same at both μ)
ETA = np.round(np.arange(0.02, 0.5001, 0.04), 4)
ZETA = np.round(np.arange(0.1, 1.0001, 0.1), 4)

#: preset name -> (μ, list of μa)
PAPER_PRESETS = {
    "paper-mu10": (10.0, np.arange(100.0, 2500.1, 100.0)),
    "paper-mu100": (100.0, np.arange(1000.0, 17000.1, 1000.0)),
}


def paper_grid(presets: tuple[str, ...] = ("paper-mu10", "paper-mu100")) -> list[dict]:
    """Parameter dicts (mu, mu_a, eta, zeta) of the paper's grid, 5460 for both presets."""
    runs = []
    for name in presets:
        mu, activities = PAPER_PRESETS[name]
        for mu_a in activities:
            for eta in ETA:
                for zeta in ZETA:
                    runs.append({"mu": mu, "mu_a": float(mu_a), "eta": float(eta),
                                 "zeta": float(zeta)})
    return runs
