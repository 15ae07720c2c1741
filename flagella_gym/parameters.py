"""Validated, immutable model parameters (all non-dimensional, see ``docs/model.md``).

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

import copy
import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

__all__ = ["MotorParams", "SwimmerParams", "PRESETS", "preset", "default_swimmer_params",
           "physical_controls", "check_range", "Range", "declared", "parameter",
           "parameter_table", "documentation", "validate", "valid_values"]


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return (f"{'(' if low_open or low is None else '['}{lo}, {hi}"
            f"{')' if high_open or high is None else ']'}")


def check_range(name: str, value: float, *, low: float | None = None, high: float | None = None,
                low_open: bool = False, high_open: bool = False) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``value`` lies in the stated range."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        raise ValueError(f"{name} must be a finite number in "
                         f"{_interval(low, high, low_open, high_open)}, got {value!r}")


@dataclass(frozen=True)
class Range:
    """The valid values of a declared number; ``high`` may name another field (its value)."""

    low: float | None = None
    high: float | str | None = None
    low_open: bool = False
    high_open: bool = False

    def check(self, name: str, value: float, owner: Any = None) -> None:
        """ValueError naming ``name`` unless ``value`` is in range (``owner`` resolves a
        field-named bound)."""
        high = getattr(owner, self.high) if isinstance(self.high, str) else self.high
        check_range(name, value, low=self.low, high=high, low_open=self.low_open,
                    high_open=self.high_open)

    def text(self) -> str:
        """The interval as text, e.g. ``(0, 1)``; a field-named bound by its name."""
        if isinstance(self.high, str):
            lo = "-inf" if self.low is None else f"{self.low:g}"
            return f"{'(' if self.low_open else '['}{lo}, {self.high}{')' if self.high_open else ']'}"
        return _interval(self.low, self.high, self.low_open, self.high_open)


def parameter(default: Any, help: str, *, unit: str = "", low: float | None = None,
              high: float | str | None = None, low_open: bool = False,
              high_open: bool = False, choices: tuple | None = None) -> Any:
    """A dataclass field declared once: default, help text, unit and valid values.

    The declaration drives validation (:func:`validate`), the command line's flags and help
    (:mod:`flagella_gym.cli`) and the parameter tables of the docs (:func:`parameter_table`).
    A bool default declares a switch; an int default an integer in the range; ``choices`` a
    name from a fixed set.
    """
    rng = None if isinstance(default, bool) or choices else Range(low, high, low_open, high_open)
    return field(default=default, metadata={"help": help, "unit": unit, "range": rng,
                                            "choices": choices})


def declared(cls: type) -> list[dataclasses.Field]:
    """The declared fields of a parameter dataclass (``cls`` or an instance), in order."""
    return [f for f in dataclasses.fields(cls) if "help" in f.metadata]


def _is_integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def validate(obj: Any) -> None:
    """Check every declared field of ``obj`` against its declaration (ValueError naming the
    field and what is valid)."""
    for f in declared(obj):
        value, rng, choices = getattr(obj, f.name), f.metadata["range"], f.metadata["choices"]
        if choices:
            if value not in choices:
                raise ValueError(f"{f.name} must be one of {choices}, got {value!r}")
        elif rng is None:
            if not isinstance(value, bool):
                raise ValueError(f"{f.name} must be True or False, got {value!r}")
        elif _is_integer(f.default) and not _is_integer(value):
            raise ValueError(f"{f.name} must be an integer in {rng.text()}, got {value!r}")
        else:
            try:
                rng.check(f.name, value, obj)
            except ValueError:
                if _is_integer(f.default):
                    raise ValueError(f"{f.name} must be an integer in {rng.text()}, "
                                     f"got {value!r}") from None
                raise


def valid_values(f: dataclasses.Field) -> str:
    """What a declared field accepts, as text: a range, the choices or True / False."""
    if f.metadata["choices"]:
        return "one of " + ", ".join(map(str, f.metadata["choices"]))
    rng = f.metadata["range"]
    if rng is None:
        return "True / False"
    return ("integer in " if _is_integer(f.default) else "") + rng.text()


def parameter_table(cls: type) -> str:
    """A Markdown table of ``cls``'s declared fields: name, default, unit, range, meaning."""
    rows = ["| name | default | unit | valid range | meaning |", "|---|---|---|---|---|"]
    for f in declared(cls):
        rows.append(f"| `{f.name}` | {f.default!r} | {f.metadata['unit'] or '–'} | "
                    f"{valid_values(f)} | {f.metadata['help']} |")
    return "\n".join(rows)


@dataclass(frozen=True)
class MotorParams:
    """Parameters of the RD model (head frame); each field's meaning and range is declared
    with it (see :func:`parameter_table`)."""

    mu: float = parameter(100.0, "shear (nexin) stiffness / bending stiffness, a²KL²/B",
                          low=0.0)
    mu_a: float = parameter(2000.0, "motor activity (motor force / bending force), aρf0L²/B",
                            low=0.0)
    eta: float = parameter(0.34, "motor attachment rate π0τ", low=0.0, high=1.0,
                           low_open=True, high_open=True)
    zeta: float = parameter(0.6, "motor internal drag a/(v0τ)", low=0.0, low_open=True)
    f_star: float = parameter(2.0, "detachment force ratio f0/fc", low=0.0, low_open=True)
    lam: float = parameter(0.0, "extra internal shear friction λ", low=0.0)
    curvature: float = parameter(0.0, "static curvature C of the beat (asymmetry; C > 0 turns "
                                 "the swimmer clockwise)", unit="1/L")
    feedback: bool = parameter(True, "sliding feedback: if False the detachment rate is "
                               "constant (no sliding control)")

    def __post_init__(self) -> None:
        validate(self)
        if self.mu_a == 0.0 and self.lam == 0.0:
            # With neither motor drag nor internal friction nothing resists shearing, so the
            # shear rate is undetermined (the DAE becomes singular).
            raise ValueError("mu_a = 0 needs lam > 0: with no motors and no internal friction "
                             "the shear rate is undetermined (set lam in (0, inf))")

    def replace(self, **changes: Any) -> "MotorParams":
        """Return a copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def replace_checked(self, **changes: Any) -> "MotorParams":
        """:meth:`replace` without validating again, for values the caller has already checked
        (an env checks the corners of its action box once, then maps every action inside it
        on each step)."""
        new = copy.copy(self)
        for name, value in changes.items():
            if not hasattr(self, name):
                raise TypeError(f"unknown parameter {name!r}")
            object.__setattr__(new, name, value)
        return new

    def as_dict(self) -> dict[str, Any]:
        """Plain dict of the fields, e.g. for netCDF attributes or JSON."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SwimmerParams(MotorParams):
    """Parameters of the free swimmer (chemoEH and decoupled models): the RD model's plus the
    hydrodynamics (sperm number, head and flagellum geometry)."""

    sp: float = parameter(1.0, "sperm number L/(Bτ/ξn)^¼, external viscosity (1: the "
                          "decoupling region; the paper ranges over 0.5–10)",
                          low=0.0, low_open=True)
    head_major: float = parameter(0.077, "head semi-major axis ε", unit="L", low=0.0, high=1.0,
                                  low_open=True, high_open=True)
    head_minor: float = parameter(0.048, "head semi-minor axis εb", unit="L", low=0.0,
                                  high="head_major", low_open=True, high_open=True)
    flagellum_radius: float = parameter(0.003, "flagellum radius εf (in the RFT log factor)",
                                        unit="L", low=0.0, high=0.1, low_open=True,
                                        high_open=True)

    def motor(self) -> MotorParams:
        """The RD-model part of these parameters."""
        return MotorParams(**{f.name: getattr(self, f.name) for f in declared(MotorParams)})


#: The paper's fitted sets (Table 1 means) and the notebook's example.
PRESETS: dict[str, dict[str, float]] = {
    "bull-sperm": dict(mu=100.0, mu_a=2000.0, eta=0.34, zeta=0.6),
    "wild-type": dict(mu=10.0, mu_a=1570.0, eta=0.096, zeta=0.96),
    "mbo2": dict(mu=10.0, mu_a=490.0, eta=0.332, zeta=0.88),
    "notebook": dict(mu=100.0, mu_a=2500.0, eta=0.14, zeta=0.3),
}


_SWIMMER_ONLY = {f.name for f in declared(SwimmerParams)} - {f.name for f in declared(MotorParams)}


def preset(name: str, *, swimmer: bool = False, **changes: Any) -> MotorParams:
    """A named parameter set (``PRESETS``) with optional changes: :class:`MotorParams`, or
    :class:`SwimmerParams` if ``swimmer`` or a swimmer field (e.g. ``sp``) is given."""
    if name not in PRESETS:
        raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {name!r}")
    cls = SwimmerParams if swimmer or _SWIMMER_ONLY & set(changes) else MotorParams
    return cls(**{**PRESETS[name], **changes})


def default_swimmer_params() -> SwimmerParams:
    """The swimmer every env, phase table and well-posedness map starts from by default: the
    bull-sperm set at Sp = 1 (inside the paper's decoupling region)."""
    return preset("bull-sperm", sp=1.0)


def physical_controls(actions: np.ndarray, names: tuple[str, ...], params: SwimmerParams,
                      activity_span: float, viscosity_span: float,
                      max_curvature: float) -> np.ndarray:
    """The envs' action map, one row per swimmer: actions (N, k) in [-1, 1] named ``names``
    (from ``activity``, ``viscosity``, ``asymmetry``) → physical controls (N, 3) = (μa, Sp, C):
    μa = μa_base · activity_span^a, Sp = Sp_base · viscosity_span^a, C = max_curvature · a;
    an action not in ``names`` holds its base value (``params``)."""
    actions = np.asarray(actions, float)
    n = actions.shape[0]
    out = np.empty((n, 3))
    out[:, 0], out[:, 1], out[:, 2] = params.mu_a, params.sp, params.curvature
    for j, name in enumerate(names):
        if name == "activity":
            out[:, 0] = params.mu_a * np.power(activity_span, actions[:, j])
        elif name == "viscosity":
            out[:, 1] = params.sp * np.power(viscosity_span, actions[:, j])
        elif name == "asymmetry":
            out[:, 2] = max_curvature * actions[:, j]
        else:
            raise ValueError(f"names must be from ('activity', 'viscosity', 'asymmetry'), "
                             f"got {name!r}")
    return out


def documentation(classes: Sequence[type], command: str) -> str:
    """The Markdown page of the declared parameters of ``classes`` (``docs/parameters.md``),
    saying which ``command`` regenerates it; a class that extends an earlier one in
    ``classes`` lists only the fields it adds."""
    sections = []
    for i, cls in enumerate(classes):
        bases = [b for b in classes[:i] if issubclass(cls, b)]
        inherited = {f.name for b in bases for f in declared(b)}
        table = "\n".join(line for line in parameter_table(cls).splitlines()
                          if not any(line.startswith(f"| `{n}` ") for n in inherited))
        extends = f" (adds to `{bases[-1].__name__}`)" if bases else ""
        sections += [f"## `{cls.__name__}`{extends}", table]
    modules = ", ".join(f"`{m}`" for m in dict.fromkeys(cls.__module__ for cls in classes))
    return "\n\n".join([
        f"# Parameters\n\nGenerated from the declarations in {modules} (`{command}`); the "
        "same declarations validate the values and make the command line's flags. Units: "
        "lengths in L (flagellum length), time in τ; see `docs/model.md`.", *sections]) + "\n"
