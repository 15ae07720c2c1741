"""Ramped control switches: the retry a :class:`~flagella_gym.simulation.Simulation` makes when
an instantaneous change of its parameters is more than the solver can resolve.

An env changes μa, Sp or C at once at the start of a step.  At the documented maxima some of
these jumps leave the beat far from anything the new parameters allow: a 9× drop of μa (6000 →
667) with Sp 0.5 → 2 leaves chemoEH with sliding rates of ±300–2000 /τ along the whole
flagellum, both teams at the detachment exponent's cap at once, and the BDF, its fresh start and
the IDA window all fail within 1e-3 τ; a reversal of C = −1.5 → 1.5 at μa = 667 makes the
decoupled model crawl through a detachment front until its step budget is spent
(docs/wellposedness.md).  The same jump spread over :data:`SWITCH_RAMP` τ is resolved in a
fraction of a second.

So when the first advance after :meth:`Simulation.set_params
<flagella_gym.simulation.Simulation.set_params>` fails, the simulation goes back to the state
before the switch (:class:`PendingSwitch`) and makes the switch again in :data:`RAMP_STAGES`
equal stages over :data:`SWITCH_RAMP` τ (geometric in the scale parameters μa and Sp, linear in
the others, e.g. C), then holds the new parameters to the end of the interval.  A switch the
solver can do at once is never ramped (its trajectory is unchanged bit for bit), and a ramped
one is counted (``statistics()["ramped_switches"]``, the envs' ``info["solver"]``).

Physically a ramp of 0.01 τ is a control that takes 0.3 % of a beat period to act, which no
real change of ATP, viscosity or asymmetry beats.  Against the instantaneous switch where both
succeed it is an O(ramp) change: the chemoEH shape 2 τ after a switch of all three controls
differs by 0.008 rad at 0.01 τ, half that at 0.005 τ (tests/test_control_ramp.py).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..parameters import MotorParams

__all__ = ["SWITCH_RAMP", "RAMP_STAGES", "SCALE_PARAMETERS", "PendingSwitch", "ramp_stages",
           "stage_ends"]

#: Duration of a ramped switch, τ (0.3 % of the bull-sperm beat period 3.35 τ).
SWITCH_RAMP = 0.01

#: Equal stages of a ramped switch (each a restart at intermediate parameters).
RAMP_STAGES = 4

#: Parameters ramped geometrically (positive scales: a 9× change of μa is spread evenly in
#: log μa); every other changed parameter is ramped linearly.
SCALE_PARAMETERS = ("mu_a", "sp")


@dataclass(frozen=True)
class PendingSwitch:
    """The state just before a parameter switch, kept until the first advance after it.

    ``t`` (τ), ``y``, ``yp`` (n,): the consistent state under ``params`` (the parameters before
    the switch); ``pose`` (3,) and ``body``: what the body needs to continue from there
    (:meth:`~flagella_gym.models.protocol.Body.save`).
    """

    t: float
    y: np.ndarray
    yp: np.ndarray
    pose: np.ndarray
    body: Any
    params: MotorParams


def ramp_stages(before: MotorParams, after: MotorParams,
                stages: int = RAMP_STAGES) -> list[MotorParams]:
    """The parameters of each stage of a ramped switch from ``before`` to ``after``: stage j
    (1 … ``stages``) is a fraction j/stages of the way (geometric for
    :data:`SCALE_PARAMETERS`, linear otherwise); the last is ``after`` itself."""
    if stages < 1:
        raise ValueError(f"stages must be an integer in [1, inf), got {stages!r}")
    changed = [f.name for f in dataclasses.fields(after)
               if getattr(before, f.name) != getattr(after, f.name)]
    out = []
    for j in range(1, stages):
        w = j / stages
        values = {}
        for name in changed:
            a, b = getattr(before, name), getattr(after, name)
            if isinstance(a, bool) or not isinstance(a, (int, float)):
                values[name] = b           # switches (e.g. feedback) change at the first stage
            elif name in SCALE_PARAMETERS and a > 0 and b > 0:
                values[name] = math.exp((1.0 - w) * math.log(a) + w * math.log(b))
            else:
                values[name] = (1.0 - w) * a + w * b
        out.append(after.replace_checked(**values))
    return out + [after]


def stage_ends(t_switch: float, t_end: float, ramp: float = SWITCH_RAMP,
               stages: int = RAMP_STAGES) -> np.ndarray:
    """End times (stages,) of the stages of a switch at ``t_switch`` (τ) in an interval ending
    at ``t_end``: ``ramp`` τ in all, at most half the interval."""
    if not t_end > t_switch:
        raise ValueError(f"t_end must exceed t_switch = {t_switch!r}, got {t_end!r}")
    length = min(ramp, 0.5 * (t_end - t_switch))
    return t_switch + length * np.arange(1, stages + 1) / stages
