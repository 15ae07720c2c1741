"""How far an env's actions may reach on the mechanistic rungs: the documented maxima of the
action spans, per rung, measured with ``flagella-gym wellposedness`` (the map is shipped as
``flagella_gym/data/wellposedness.json``; docs/wellposedness.md, docs/wellposedness.png).

At constant controls both mechanistic models are well posed and beat over the whole measured
grid (μa/μa_base 1/4–4, |C| ≤ 2, Sp/Sp_base 1/8–8).  Under random extreme actions (every action
at ±1, redrawn every step) the maxima below ran without a solver failure at control intervals
from 0.05 to 5 τ (a switch the solver cannot make at once is ramped,
:mod:`flagella_gym.simulation.control_ramp`).  Beyond the maxima (e.g. activity_span 4,
max_curvature 2) a large fraction of such steps failed, so a span combination outside the box
is refused when the env is made.

The viscosity span differs between the rungs for a physical reason, not a numerical one.
chemoEH resolves the fluid's moments on the flagellum, so its beat slows and its wave shortens
as Sp rises past the decoupling region (the paper's Fig. 5; docs/model.md §8): it takes
Sp/Sp_base up to 8.  The decoupled rung's beat is the RD beat, which does not depend on Sp (all
its drag scales with Sp⁴, so a rigid-body motion from a fixed beat does not either): it stands
for the mechanics only while the fluid does not shape the beat, the decoupling region
Ĥ = std(N)/std(μγ) < 5 %.  On the shipped map chemoEH's Ĥ stays below 5 % up to Sp/Sp_base =
2.5 at every activity and curvature of the widest box, and passes it at 3 (at the lowest
activity), so the decoupled rung refuses a wider viscosity span and names the rung to use.
"""

from __future__ import annotations

__all__ = ["MAX_SPANS", "RUNG_MAX_SPANS", "DECOUPLING_LIMIT", "max_spans", "check_spans"]

#: Ĥ = std(N)/std(μγ) below which the fluid does not shape the beat (the paper's decoupling
#: region, Fig. 5b)
DECOUPLING_LIMIT = 0.05

#: the documented maximum of each span on each mechanistic rung (activity_span,
#: viscosity_span: factors > 1; max_curvature: |C| at action ±1)
RUNG_MAX_SPANS = {
    "chemoeh": {"activity_span": 3.0, "viscosity_span": 8.0, "max_curvature": 1.5},
    "decoupled": {"activity_span": 3.0, "viscosity_span": 2.5, "max_curvature": 1.5},
}

#: the box every mechanistic rung takes (a model registered without its own entry gets it)
MAX_SPANS = {name: min(spans[name] for spans in RUNG_MAX_SPANS.values())
             for name in ("activity_span", "viscosity_span", "max_curvature")}


def max_spans(model: str) -> dict[str, float]:
    """The documented maxima of ``model``'s spans (:data:`RUNG_MAX_SPANS`, else
    :data:`MAX_SPANS`)."""
    return dict(RUNG_MAX_SPANS.get(model, MAX_SPANS))


def _why(model: str, name: str) -> str:
    """The reason a span stops where it does on ``model``, for the error message."""
    if name == "viscosity_span" and model == "decoupled":
        wide = max(RUNG_MAX_SPANS, key=lambda m: RUNG_MAX_SPANS[m]["viscosity_span"])
        return (f"beyond it the fluid shapes the beat (Ĥ > {DECOUPLING_LIMIT:.0%}), which the "
                f"decoupled beat cannot follow: its beat does not depend on Sp; use "
                f"model=\"{wide}\" for viscosity_span ≤ "
                f"{RUNG_MAX_SPANS[wide]['viscosity_span']:g}")
    return "the measured well-posed region"


def check_spans(activity_span: float, viscosity_span: float, max_curvature: float,
                model: str = "chemoeh") -> None:
    """ValueError naming the first span beyond ``model``'s documented maximum, with the valid
    box and the reason (docs/wellposedness.md)."""
    maxima = max_spans(model)
    given = {"activity_span": activity_span, "viscosity_span": viscosity_span,
             "max_curvature": max_curvature}
    for name, value in given.items():
        if value > maxima[name] * (1 + 1e-12):
            others = ", ".join(f"{k} ≤ {v:g}" for k, v in maxima.items() if k != name)
            low = "(0, " if name == "max_curvature" else "(1, "
            raise ValueError(
                f"{name} must be in {low}{maxima[name]:g}] on the {model} rung (with {others}:"
                f" {_why(model, name)}, docs/wellposedness.md), got {value!r}")
