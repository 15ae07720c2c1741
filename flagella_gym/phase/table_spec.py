"""What a phase table is built from: :class:`TableSpec` (its hash is the table's key), the
shipped tables' specs (:func:`default_spec`, :func:`viscosity_spec`; by name in
:data:`SHIPPED_SPECS`) and the indices of its grid.

For every control u = (μa, C, Sp) of a grid the swimmer's beat is a periodic orbit of period
T(u); a table samples each orbit at ``phases`` equally spaced table phases (:mod:`.table`).

Grid (axes, shape (n_activity, n_asymmetry, n_viscosity)): μa = μa_base·activity_span^a,
C = max_curvature·c, Sp = Sp_base·viscosity_span^v for a, c, v on equally spaced points of
[-1, 1] (odd counts, so the base control is a grid point).  A viscosity axis of one point means
the table does not depend on Sp (exact for the decoupled model, whose drag all scales with Sp⁴).

Viscosity axis (``viscosity_model``, e.g. "chemoeh"): the decoupled beat does not depend on Sp,
so the Sp dependence comes from the viscosity model's limit cycles, combined with the table
model's in :func:`~.assembly.assemble`.  The viscosity model's cycles at v = 0 are *reference
points* of the build (index (i, j, :data:`REFERENCE`)), not grid points.

Beyond the decoupling region (Sp/Sp_base > 2 on the bull-sperm set) the beat itself changes
with Sp, so no decoupled cycle stands for it: :func:`viscosity_spec` tabulates chemoEH's own
cycles along a fine viscosity axis, for envs whose only action is the viscosity (one-point
activity and asymmetry axes; docs/phase-model.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..parameters import SwimmerParams, check_range, default_swimmer_params
from ..simulation.options import SolverOptions

__all__ = ["FORMAT", "OVERSAMPLE", "REFERENCE", "POINT_MODELS", "StaleTableError", "TableSpec",
           "default_spec", "viscosity_spec", "SHIPPED_SPECS", "grid_indices", "build_indices"]

#: bump when the stored layout or the way tables are computed changes (5: fields on 16-bit
#: levels, stored by :mod:`.field_codec`)
FORMAT = 5
#: the models whose limit cycles a table can hold
POINT_MODELS = ("decoupled", "chemoeh")
#: viscosity index of a build's reference points (the viscosity model at v = 0)
REFERENCE = -1
OVERSAMPLE = 4  # samples per stored phase while building (anti-aliasing; see sampling)


class StaleTableError(ValueError):
    """A table built from other parameters, options, grid or format than asked for."""


@dataclass(frozen=True)
class TableSpec:
    """Everything a table is built from (its hash is the table's key).

    Attributes:
        model: "decoupled" or "chemoeh": the model whose limit cycles are tabulated.
        params: base swimmer parameters (actions 0).
        points: arclength nodes m of the solver (the env's ``points``).
        rtol: solver relative tolerance.
        activity_span, viscosity_span: factors of the log-scaled ranges (> 1).
        max_curvature: |C| at c = ±1 (> 0).
        n_activity, n_asymmetry, n_viscosity: grid points per axis (odd, ≥ 1; 1 = the axis
            is not tabulated and the table holds its base value for every control).
        phases: samples M per period (≥ 8, even).
        settle: τ run before a cycle is sampled (the cached cycles' settle time).
        relaxation, phase_relaxation: the phase model's transient constants τ_k (τ) per axis
            (activity, asymmetry, viscosity), measured from step responses of the decoupled
            model (docs/phase-model.md); the isochron calibration below is made with them.
        falling_relaxation: None, or the transient constants τ_k (τ) of both effective
            controls while a control falls (u_k < ũ_k; :mod:`.swimmer`), where the beat takes
            a lower value more slowly than a higher one.  Part of the key only when set.
        switch_time: τ after a switch from the base cycle at which the isochron offset of
            each cycle is measured (0: no calibration, phases aligned by the mode only).  The
            switches run in the model of the point (``point_model``), from that model's base
            cycle.
        viscosity_model: None, or the model ("chemoeh") whose change with Sp makes the grid
            points with v ≠ 0 (module docstring); needs n_viscosity > 1.  Part of the key
            only when set (tables without it keep their keys).
    """

    model: str = "decoupled"
    params: SwimmerParams = field(default_factory=default_swimmer_params)
    points: int = 51
    rtol: float = 1e-6
    activity_span: float = 1.5
    viscosity_span: float = 2.0
    max_curvature: float = 1.0
    n_activity: int = 9
    n_asymmetry: int = 9
    n_viscosity: int = 1
    phases: int = 64
    settle: float = 60.0
    relaxation: tuple[float, float, float] = (0.3, 0.5, 1.0)
    phase_relaxation: tuple[float, float, float] = (0.3, 0.5, 1.0)
    switch_time: float = 24.0
    viscosity_model: str | None = None
    falling_relaxation: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.model not in POINT_MODELS:
            raise ValueError(f"model must be one of {POINT_MODELS}, got {self.model!r}")
        if self.viscosity_model is not None:
            if self.viscosity_model not in POINT_MODELS or self.viscosity_model == self.model:
                raise ValueError(f"viscosity_model must be None or one of {POINT_MODELS} "
                                 f"other than model {self.model!r}, got "
                                 f"{self.viscosity_model!r}")
            if self.n_viscosity == 1:
                raise ValueError("viscosity_model needs a viscosity axis: n_viscosity must be "
                                 "an odd integer in [3, inf), got 1")
        if not isinstance(self.params, SwimmerParams):
            raise ValueError(f"params must be SwimmerParams, got {type(self.params).__name__}")
        check_range("activity_span", self.activity_span, low=1.0, low_open=True)
        check_range("viscosity_span", self.viscosity_span, low=1.0, low_open=True)
        check_range("max_curvature", self.max_curvature, low=0.0, low_open=True)
        check_range("settle", self.settle, low=0.0, low_open=True)
        for name in ("n_activity", "n_asymmetry", "n_viscosity"):
            n = getattr(self, name)
            if not isinstance(n, (int, np.integer)) or n < 1 or n % 2 == 0:
                raise ValueError(f"{name} must be an odd integer in [1, inf), got {n!r}")
        if not isinstance(self.phases, (int, np.integer)) or self.phases < 8 or self.phases % 2:
            raise ValueError(f"phases must be an even integer in [8, inf), got {self.phases!r}")
        if not isinstance(self.points, (int, np.integer)) or self.points < 5:
            raise ValueError(f"points must be an integer in [5, inf), got {self.points!r}")
        for name in ("relaxation", "phase_relaxation", "falling_relaxation"):
            value = getattr(self, name)
            if value is None and name == "falling_relaxation":
                continue
            if len(value) != 3 or not all(math.isfinite(x) and x > 0 for x in value):
                raise ValueError(f"{name} must be 3 finite times in (0, inf) τ, got {value!r}")
            object.__setattr__(self, name, tuple(float(x) for x in value))
        check_range("switch_time", self.switch_time, low=0.0)

    def options(self) -> SolverOptions:
        """The solver options of every cycle (those of the env: BDF, ``points``, ``rtol``)."""
        return SolverOptions(points=self.points, rtol=self.rtol)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Normalised grid coordinates (a, c, v) of each axis, each in [-1, 1]."""
        return tuple(np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
                     for n in (self.n_activity, self.n_asymmetry, self.n_viscosity))

    def point_model(self, v: float) -> str:
        """The model whose limit cycle is computed at viscosity coordinate v: the
        viscosity model off v = 0 (when set), the table's model otherwise."""
        return self.viscosity_model if self.viscosity_model and v != 0 else self.model

    def point_params(self, a: float, c: float, v: float) -> SwimmerParams:
        """Swimmer parameters at normalised control (a, c, v) (the env's action map)."""
        p = self.params
        return p.replace(mu_a=p.mu_a * self.activity_span ** float(a),
                         curvature=self.max_curvature * float(c),
                         sp=p.sp * self.viscosity_span ** float(v))

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["params"] = self.params.as_dict()
        d["relaxation"], d["phase_relaxation"] = list(self.relaxation), list(self.phase_relaxation)
        for name in ("viscosity_model", "falling_relaxation"):
            if d[name] is None:
                del d[name]   # keys of tables without them unchanged
            elif name == "falling_relaxation":
                d[name] = list(d[name])
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TableSpec:
        d = dict(d)
        d["params"] = SwimmerParams(**d["params"])
        for name in ("relaxation", "phase_relaxation", "falling_relaxation"):
            if d.get(name) is not None:
                d[name] = tuple(d[name])
        return cls(**d)

    def key(self) -> str:
        """Hash of the spec and the table format (identifies a table)."""
        blob = json.dumps({"format": FORMAT, "oversample": OVERSAMPLE, **self.as_dict()},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


def default_spec(**changes) -> TableSpec:
    """The spec of the shipped table (bull sperm, the env's default spans; viscosity axis
    v = -1, 0, 1 from chemoEH), with ``changes`` (e.g. the env's parameters and spans)."""
    return TableSpec(**{"n_viscosity": 3, "viscosity_model": "chemoeh", **changes})


def viscosity_spec(**changes) -> TableSpec:
    """The spec of the shipped chemoEH viscosity table: chemoEH's own limit cycles at
    Sp = Sp_base·8^v on 65 points of v (Sp 1/8 to 8, steps of 8^(1/32) ≈ 1.07: the speed falls
    fivefold between Sp 5 and 7, and a coarser axis missed that knee by up to 60 %), activity
    and asymmetry at their base values (one-point axes), with the viscosity axis' transient
    constants fitted to chemoEH's responses to steps in Sp, up and down (docs/phase-model.md).
    ``changes`` as for :func:`default_spec`."""
    return TableSpec(**{"model": "chemoeh", "viscosity_span": 8.0, "n_activity": 1,
                        "n_asymmetry": 1, "n_viscosity": 65,
                        "relaxation": VISCOSITY_RELAXATION,
                        "phase_relaxation": VISCOSITY_RELAXATION,
                        "falling_relaxation": VISCOSITY_FALLING_RELAXATION, **changes})


#: transient constants (activity, asymmetry, viscosity), τ, of :func:`viscosity_spec` while a
#: control rises and while it falls: the viscosity ones fitted to chemoEH's steps up and down
#: in Sp (docs/phase-model.md); the other axes are one-point there, so theirs never act
VISCOSITY_RELAXATION = (0.3, 0.5, 1.0)
VISCOSITY_FALLING_RELAXATION = (0.3, 0.5, 4.0)

#: the shipped tables by name (``flagella-gym phase-tables --ship NAME``): their specs, whose
#: files are ``flagella_gym/phase/data/NAME.npz``
SHIPPED_SPECS = {"bull-sperm": default_spec, "bull-sperm-viscosity": viscosity_spec}


def grid_indices(spec: TableSpec) -> list[tuple[int, int, int]]:
    """Every grid point's index (i, j, k), activity slowest."""
    return [(i, j, k) for i in range(spec.n_activity) for j in range(spec.n_asymmetry)
            for k in range(spec.n_viscosity)]


def build_indices(spec: TableSpec) -> list[tuple[int, int, int]]:
    """The grid points and (with a viscosity model) the reference points (i, j, REFERENCE)."""
    refs = ([(i, j, REFERENCE) for i in range(spec.n_activity)
             for j in range(spec.n_asymmetry)] if spec.viscosity_model else [])
    return grid_indices(spec) + refs
