"""What a sweep computes: a model, a run length and a grid of parameter lists.

TOML layout (``flagella-gym sweep SPEC.toml``)::

    model = "rd"            # "rd", "decoupled" or "chemoeh"
    t_end = 100.0           # τ per run
    points = 101            # optional: arclength points (default 101)
    rtol = 1e-6             # optional
    save_every = 0.01       # optional: output interval, τ
    output = "mode"         # optional: "mode" (fundamental mode + measures) or "arrays"
    early_stop = false      # optional: stop a run once its mode has converged (sweeps/early_stop.py)
    [grid]                  # lists; every combination is one run
    mu = [100.0]
    mu_a = [1000.0, 2000.0]
    eta = [0.14, 0.34]
    zeta = [0.3, 0.6]
    # sp = [1.0, 3.0]; curvature = [0.0]   (optional)
    [fixed]                 # optional: other parameters, one value each (f_star, lam, ...)

Presets ``paper-mu10`` and ``paper-mu100`` are the paper's grid (docs/model.md), RD, 100 τ.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import sys
from dataclasses import asdict, dataclass, field
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

from ..models import get_model
from ..parameters import MotorParams, SwimmerParams, check_range
from .grid import ETA, PAPER_PRESETS, ZETA

__all__ = ["SweepSpec", "Run", "load_spec", "GRID_NAMES", "OUTPUTS"]

GRID_NAMES = ("mu", "mu_a", "eta", "zeta", "sp", "curvature")
FIXED_NAMES = ("f_star", "lam", "feedback", "head_major", "head_minor", "flagellum_radius")
OUTPUTS = ("mode", "arrays")


@dataclass(frozen=True)
class Run:
    """One simulation of a sweep; ``run_id`` is a hash of everything that defines it."""

    model: str
    params: dict[str, Any]
    t_end: float
    points: int
    rtol: float
    save_every: float
    output: str
    early_stop: bool = False

    @property
    def run_id(self) -> str:
        fields = asdict(self)
        if not self.early_stop:        # the ids of runs without it stay what they were
            del fields["early_stop"]
        text = json.dumps(fields, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def record_stub(self) -> dict[str, Any]:
        """The fields every record of this run starts with: id, model, parameters, settings."""
        stub = {"run_id": self.run_id, "model": self.model, **self.params, "t_end": self.t_end,
                "points": self.points, "rtol": self.rtol, "save_every": self.save_every}
        if self.early_stop:
            stub["early_stop"] = True
        return stub

    def parameters(self) -> MotorParams | SwimmerParams:
        """The validated parameter object of this run."""
        return get_model(self.model).params_type(**self.params)


@dataclass(frozen=True)
class SweepSpec:
    """A grid sweep; see the module docstring for the TOML form."""

    model: str
    t_end: float
    grid: dict[str, tuple[float, ...]]
    fixed: dict[str, Any] = field(default_factory=dict)
    points: int = 101
    rtol: float = 1e-6
    save_every: float = 0.01
    output: str = "mode"
    early_stop: bool = False

    def __post_init__(self):
        model = get_model(self.model)       # ValueError naming the registered models
        check_range("t_end", self.t_end, low=0.0, low_open=True)
        check_range("rtol", self.rtol, low=0.0, high=1e-2, low_open=True)
        check_range("save_every", self.save_every, low=0.0, high=self.t_end, low_open=True)
        if not isinstance(self.points, int) or self.points < 5:
            raise ValueError(f"points must be an integer in [5, inf), got {self.points!r}")
        if self.output not in OUTPUTS:
            raise ValueError(f"output must be one of {OUTPUTS}, got {self.output!r}")
        if not isinstance(self.early_stop, bool):
            raise ValueError(f"early_stop must be true or false, got {self.early_stop!r}")
        for name, values in self.grid.items():
            if name not in GRID_NAMES:
                raise ValueError(f"grid: unknown parameter {name!r}; valid: {GRID_NAMES}")
            if not values:
                raise ValueError(f"grid.{name} must be a non-empty list")
        missing = {"mu", "mu_a", "eta", "zeta"} - set(self.grid) - set(self.fixed)
        if missing:
            raise ValueError(f"grid needs values for {sorted(missing)}")
        for name in self.fixed:
            if name not in FIXED_NAMES + GRID_NAMES:
                raise ValueError(f"fixed: unknown parameter {name!r}")
        if not issubclass(model.params_type, SwimmerParams) and (
                {"sp"} & (set(self.grid) | set(self.fixed))):
            raise ValueError("sp applies to the swimmer models only (model 'decoupled' or "
                             "'chemoeh')")
        for run in self.runs():  # every grid point must be a valid parameter set
            run.parameters()

    def runs(self) -> list[Run]:
        """Every grid combination, in a fixed order."""
        names = list(self.grid)
        out = []
        for values in itertools.product(*(self.grid[n] for n in names)):
            params = {**self.fixed, **{n: float(v) for n, v in zip(names, values)}}
            out.append(Run(self.model, params, float(self.t_end), self.points,
                           float(self.rtol), float(self.save_every), self.output,
                           self.early_stop))
        return out

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "grid": {k: list(v) for k, v in self.grid.items()}}


def _preset(name: str) -> SweepSpec:
    mu, activities = PAPER_PRESETS[name]
    return SweepSpec("rd", 100.0, {"mu": (mu,), "mu_a": tuple(float(a) for a in activities),
                                   "eta": tuple(map(float, ETA)),
                                   "zeta": tuple(map(float, ZETA))})


def load_spec(source: str) -> SweepSpec:
    """A preset name (``paper-mu10``, ``paper-mu100``) or the path of a TOML spec."""
    if source in PAPER_PRESETS:
        return _preset(source)
    try:
        with open(source, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise ValueError(f"SPEC must be a TOML file or one of {sorted(PAPER_PRESETS)}, "
                         f"got {source!r}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"SPEC {source!r} is not valid TOML: {exc}") from None
    except OSError as exc:
        raise ValueError(f"SPEC {source!r}: {exc.strerror}") from None
    unknown = set(data) - {"model", "t_end", "grid", "fixed", "points", "rtol", "save_every",
                           "output", "early_stop"}
    if unknown:
        raise ValueError(f"spec: unknown keys {sorted(unknown)}")
    for key in ("model", "t_end", "grid"):
        if key not in data:
            raise ValueError(f"spec: missing {key!r}")
    grid = {k: tuple(v if isinstance(v, list) else [v]) for k, v in data["grid"].items()}
    return SweepSpec(**{**data, "grid": grid})
