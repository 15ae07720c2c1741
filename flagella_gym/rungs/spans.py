"""How far an env's actions may reach on the mechanistic rungs: the documented maxima of the
action spans, measured with ``flagella-gym wellposedness`` (the map is shipped as
``flagella_gym/data/wellposedness.json``; docs/wellposedness.md, docs/wellposedness.png).

At constant controls both mechanistic models are well posed and beat over the whole measured
grid (μa/μa_base 1/4–4, |C| ≤ 2, Sp/Sp_base 1/2–2).  Under random extreme actions (every action
at ±1, redrawn every step) the maxima below ran without a solver failure at control intervals
from 0.05 to 5 τ (a switch the solver cannot make at once is ramped,
:mod:`flagella_gym.simulation.control_ramp`).  Beyond the maxima (e.g. activity_span 4,
viscosity_span 4, max_curvature 2) a large fraction of such steps failed, so a span
combination outside the box is refused when the env is made.
"""

from __future__ import annotations

__all__ = ["MAX_SPANS", "check_spans"]

#: the documented maximum of each span (activity_span, viscosity_span: factors > 1;
#: max_curvature: |C| at action ±1)
MAX_SPANS = {"activity_span": 3.0, "viscosity_span": 2.0, "max_curvature": 1.5}


def check_spans(activity_span: float, viscosity_span: float, max_curvature: float) -> None:
    """ValueError naming the first span beyond its documented maximum, with the valid box."""
    given = {"activity_span": activity_span, "viscosity_span": viscosity_span,
             "max_curvature": max_curvature}
    for name, value in given.items():
        if value > MAX_SPANS[name] * (1 + 1e-12):
            others = ", ".join(f"{k} ≤ {v:g}" for k, v in MAX_SPANS.items() if k != name)
            low = "(0, " if name == "max_curvature" else "(1, "
            raise ValueError(
                f"{name} must be in {low}{MAX_SPANS[name]:g}] on the mechanistic rungs (with "
                f"{others}: the measured well-posed region, docs/wellposedness.md), got "
                f"{value!r}")
