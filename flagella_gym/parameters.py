"""Validated, immutable model parameters (all non-dimensional, see ``MODEL.md``).

Two objects:

* :class:`MotorParams` -- everything the RD beat model needs: passive elasticity (``mu``),
  the dynein teams (``mu_a``, ``eta``, ``zeta``, ``f_star``), internal friction ``lam``,
  static curvature ``curvature`` and the sliding-feedback switch.
* :class:`SwimmerParams` -- a :class:`MotorParams` plus the hydrodynamics of the free
  swimmer: sperm number ``sp`` and head / flagellum geometry.

Bad values raise :class:`ValueError` naming the parameter and its valid range, so a sweep or
an env never starts a solver on nonsense.  The objects are frozen dataclasses: hashable, usable
as cache keys, and changed only through :func:`dataclasses.replace` (which re-validates).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["MotorParams", "SwimmerParams", "PRESETS", "preset", "check_range"]


def check_range(name: str, value: float, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, high_open: bool = False) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``value`` lies in the stated range."""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    interval = f"{'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        raise ValueError(f"{name} must be a finite number in {interval}, got {value!r}")


@dataclass(frozen=True)
class MotorParams:
    """Parameters of the RD model (head frame).

    Attributes:
        mu: shear (nexin) stiffness / bending stiffness, a²KL²/B. Range [0, inf).
        mu_a: motor activity, aρf0L²/B. Range [0, inf).
        eta: motor attachment rate π0τ. Range (0, 1).
        zeta: motor internal drag a/(v0τ). Range (0, inf).
        f_star: detachment force ratio f0/fc. Range (0, inf).
        lam: extra internal shear friction λ. Range [0, inf).
        curvature: static curvature C of the beat (asymmetry). Any finite value.
        feedback: if False the detachment rate is constant (no sliding control).
    """

    mu: float = 100.0
    mu_a: float = 2000.0
    eta: float = 0.34
    zeta: float = 0.6
    f_star: float = 2.0
    lam: float = 0.0
    curvature: float = 0.0
    feedback: bool = True

    def __post_init__(self) -> None:
        check_range("mu", self.mu, low=0.0)
        check_range("mu_a", self.mu_a, low=0.0)
        check_range("eta", self.eta, low=0.0, high=1.0, low_open=True, high_open=True)
        check_range("zeta", self.zeta, low=0.0, low_open=True)
        check_range("f_star", self.f_star, low=0.0, low_open=True)
        check_range("lam", self.lam, low=0.0)
        check_range("curvature", self.curvature)
        if not isinstance(self.feedback, bool):
            raise ValueError(f"feedback must be True or False, got {self.feedback!r}")
        if self.mu_a == 0.0 and self.lam == 0.0:
            # With neither motor drag nor internal friction nothing resists shearing, so the
            # shear rate is undetermined (the DAE becomes singular).
            raise ValueError("mu_a = 0 needs lam > 0: with no motors and no internal friction "
                             "the shear rate is undetermined (set lam in (0, inf))")

    def replace(self, **changes: Any) -> "MotorParams":
        """Return a copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict of the fields, e.g. for netCDF attributes or JSON."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SwimmerParams(MotorParams):
    """Parameters of the free swimmer (chemoEH and decoupled models).

    Attributes (besides those of :class:`MotorParams`):
        sp: sperm number L/(Bτ/ξn)^¼, external viscosity. Range (0, inf); 1 is the
            decoupling region, 0.5 - 10 the paper's range.
        head_major: head semi-major axis / L (ε). Range (0, 1).
        head_minor: head semi-minor axis / L (εb). Range (0, head_major).
        flagellum_radius: flagellum radius / L (εf, in the RFT log factor). Range (0, 0.1).
    """

    sp: float = 1.0
    head_major: float = 0.077
    head_minor: float = 0.048
    flagellum_radius: float = 0.003

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("sp", self.sp, low=0.0, low_open=True)
        check_range("head_major", self.head_major, low=0.0, high=1.0, low_open=True, high_open=True)
        check_range("head_minor", self.head_minor, low=0.0, high=self.head_major, low_open=True,
               high_open=True)
        check_range("flagellum_radius", self.flagellum_radius, low=0.0, high=0.1, low_open=True,
               high_open=True)

    def motor(self) -> MotorParams:
        """The RD-model part of these parameters."""
        names = [f.name for f in dataclasses.fields(MotorParams)]
        return MotorParams(**{n: getattr(self, n) for n in names})


#: The paper's fitted sets (Table 1 means) and the notebook's example.
PRESETS: dict[str, dict[str, float]] = {
    "bull-sperm": dict(mu=100.0, mu_a=2000.0, eta=0.34, zeta=0.6),
    "wild-type": dict(mu=10.0, mu_a=1570.0, eta=0.096, zeta=0.96),
    "mbo2": dict(mu=10.0, mu_a=490.0, eta=0.332, zeta=0.88),
    "notebook": dict(mu=100.0, mu_a=2500.0, eta=0.14, zeta=0.3),
}


def preset(name: str, **changes: Any) -> MotorParams:
    """A :class:`MotorParams` for a named preset (``PRESETS``), with optional changes."""
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {name!r}")
    return MotorParams(**{**PRESETS[name], **changes})
