"""Limit-cycle tables of the phase-reduced swimmer: what they hold, how they are built, loaded
and checked.

For every control u = (μa, C, Sp) of a grid the swimmer's beat is a periodic orbit of period
T(u).  A table samples each orbit at ``phases`` equally spaced *table phases* ψ ∈ [0, 1):

* ``velocity`` (…, M, 3): head-frame body velocity (U_x, U_y, Ω) of the base, L/τ and rad/τ;
* ``gamma``, ``n_plus``, ``n_minus`` (…, M, m): shear angle (rad) and bound fractions at all m
  arclength nodes (so any sensor layout can be served), on 16-bit levels per grid point
  (error ≤ 7.7e-6 of the point's range; stored compressed by :mod:`.field_codec`);
* ``period`` (…): T(u), τ;
* ``isochron_offset`` o (…): the model's phase is φ = ψ − o(u) (see below);
* ``snapshot_phase`` (…): the model phase φ of the cached limit-cycle snapshot 0 of u
  (:func:`flagella_gym.envs.limit_cycle.limit_cycle`; at viscosity points, below, the cycle of
  the viscosity model); snapshot k sits at φ ≈ snapshot_phase + k / (number of snapshots)
  (:meth:`PhaseTables.snapshot_phases`).

Phase convention.  φ = ψ = 0 is snapshot 0 of the *base* control's cached cycle (actions 0;
o = 0 there), so the decoupled env's reset on snapshot k and a phase-model reset at φ = k/16
start from the same beat state.  Every other cycle's samples are shifted so that its
fundamental Fourier mode of γ(s, ψ) is in phase (least squares over s) with the base cycle's:
neighbouring cycles blend in phase and ψ is continuous in the control.  The isochron offset o(u)
then makes φ the beat's *asymptotic* phase: a switch of the decoupled model out of the base
cycle to u lands, ``switch_time`` τ later, at ψ = φ_model + o(u) (mean over SWITCH_SNAPSHOTS).

Grid (axes, shape (n_activity, n_asymmetry, n_viscosity)): μa = μa_base·activity_span^a,
C = max_curvature·c, Sp = Sp_base·viscosity_span^v for a, c, v on equally spaced points of
[-1, 1] (odd counts, so the base control is a grid point).  A viscosity axis of one point means
the table does not depend on Sp (exact for the decoupled model, whose drag all scales with Sp⁴).

Viscosity axis (``viscosity_model``, e.g. "chemoeh"): the decoupled beat does not depend on Sp,
so the Sp dependence comes from the viscosity model's limit cycles.  A grid point (a, c, v ≠ 0)
holds the table model's cycle at (a, c, 0) plus the viscosity model's change from Sp_base to
Sp(v) at (a, c): X(a, c, v) = X_model(a, c, 0) + X_visc(a, c, v) − X_visc(a, c, 0) for the
phase-aligned velocity and field series, T(a, c, v) = T_model(a, c, 0)·T_visc(a, c, v) /
T_visc(a, c, 0).  The slice v = 0 is the table model's alone (bit for bit the table without a
viscosity axis), the table is continuous across v = 0, and the viscosity *effect* is the
viscosity model's; the gap between the two models at Sp_base (decoupled vs chemoEH: 3.5 % of the
speed at the base control) is carried along the whole axis (docs/phase-model.md).  The
viscosity model's cycles at v = 0 are *reference points* of the build (index (i, j, -1)), not
grid points.

Building: one record per grid point in a sweep store (:mod:`flagella_gym.sweeps.store`) through
Dask (:func:`build_tables`, resumable: a killed build recomputes only the points without a
record), then assembled into one ``.npz`` with a JSON header (spec, format, key).  Loading checks
the format and the key (a hash of the spec: model, parameters, solver options, grid, phases,
settle time, transient constants, switch time; and of the format) against what the caller asks
for: a mismatch raises :class:`StaleTableError` saying which command rebuilds it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..parameters import SwimmerParams, check_range
from . import field_codec

__all__ = [
    "DATA_DIR",
    "DEFAULT_TABLE",
    "FORMAT",
    "PhaseTables",
    "StaleTableError",
    "TableSpec",
    "assemble",
    "build_point",
    "build_tables",
    "cache_path",
    "covers",
    "default_spec",
    "default_tables",
    "load_tables",
    "tables_for",
]

#: bump when the stored layout or the way tables are computed changes (5: fields on 16-bit
#: levels, stored by :mod:`.field_codec`)
FORMAT = 5
#: the quantised field arrays, each stored as ``<name>.levels``/``.lo``/``.hi``/``.shape``
FIELD_NAMES = ("gamma", "n_plus", "n_minus")
DATA_DIR = Path(__file__).parent / "data"
DEFAULT_TABLE = DATA_DIR / "bull-sperm.npz"
_POINT_MODELS = ("decoupled", "chemoeh")
#: viscosity index of a build's reference points (the viscosity model at v = 0; module docstring)
REFERENCE = -1
OVERSAMPLE = 4  # samples per stored phase while building (anti-aliasing; see build_point)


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
        switch_time: τ after a switch from the base cycle at which the isochron offset of
            each cycle is measured (0: no calibration, phases aligned by the mode only).  The
            switches run in the model of the point (``point_model``), from that model's base
            cycle.
        viscosity_model: None, or the model ("chemoeh") whose change with Sp makes the grid
            points with v ≠ 0 (module docstring); needs n_viscosity > 1.  Part of the key
            only when set (tables without it keep their keys).
    """

    model: str = "decoupled"
    params: SwimmerParams = field(default_factory=lambda: _default_params())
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

    def __post_init__(self) -> None:
        if self.model not in _POINT_MODELS:
            raise ValueError(f"model must be one of {_POINT_MODELS}, got {self.model!r}")
        if self.viscosity_model is not None:
            if self.viscosity_model not in _POINT_MODELS or self.viscosity_model == self.model:
                raise ValueError(f"viscosity_model must be None or one of {_POINT_MODELS} "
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
        for name in ("relaxation", "phase_relaxation"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(x) and x > 0 for x in value):
                raise ValueError(f"{name} must be 3 finite times in (0, inf) τ, got {value!r}")
            object.__setattr__(self, name, tuple(float(x) for x in value))
        check_range("switch_time", self.switch_time, low=0.0)

    def options(self):
        """The solver options of every cycle (those of the env: BDF, ``points``, ``rtol``)."""
        from ..simulation import SolverOptions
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
        if d["viscosity_model"] is None:
            del d["viscosity_model"]   # keys of tables without a viscosity model unchanged
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TableSpec:
        d = dict(d)
        d["params"] = SwimmerParams(**d["params"])
        for name in ("relaxation", "phase_relaxation"):
            if name in d:
                d[name] = tuple(d[name])
        return cls(**d)

    def key(self) -> str:
        """Hash of the spec and the table format (identifies a table)."""
        blob = json.dumps({"format": FORMAT, "oversample": OVERSAMPLE, **self.as_dict()},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _default_params() -> SwimmerParams:
    from ..envs.base import default_params
    return default_params()


def default_spec(**changes) -> TableSpec:
    """The spec of the shipped table (bull sperm, the env's default spans; viscosity axis
    v = -1, 0, 1 from chemoEH), with ``changes`` (e.g. the env's parameters and spans)."""
    return TableSpec(**{"n_viscosity": 3, "viscosity_model": "chemoeh", **changes})


# -- one grid point ----------------------------------------------------------------------
def build_point(spec: TableSpec, a: float, c: float, v: float, *,
                model: str | None = None, switches: bool = True) -> dict[str, np.ndarray]:
    """Sample the limit cycle of ``model`` (default: ``spec.point_model(v)``) at normalised
    control (a, c, v) over one period.

    Returns arrays in the cycle's own phase (φ' = 0 at its cached snapshot 0): ``velocity``
    (M, 3), ``gamma``, ``n_plus``, ``n_minus`` (M, m), ``period`` (), ``mode`` (m,) complex
    fundamental Fourier mode of γ over φ' (used to align phases across cycles), and (with
    ``switches``) the isochron calibration's ``switch_gamma`` and ``switch_start`` (S, m).
    """
    from ..envs.limit_cycle import limit_cycle
    from ..simulation import Simulation
    model = model or spec.point_model(v)
    params = spec.point_params(a, c, v)
    cycle = limit_cycle(model, params, spec.options(), settle=spec.settle)
    period = _refined_period(Simulation.restore(cycle.snapshots[0]), cycle.period)
    sim = Simulation.restore(cycle.snapshots[0])
    t0, m = sim.t, spec.points
    # Sample OVERSAMPLE× finer and keep harmonics below M/2: the 51-node beat carries a few %
    # at harmonic ~60 (the wave crossing the nodes) that M samples would alias onto harmonic 3.
    fine = spec.phases * OVERSAMPLE
    velocity = np.empty((fine, 3))
    fields = {k: np.empty((fine, m)) for k in ("gamma", "n_plus", "n_minus")}
    for j in range(fine):
        if j:
            sim.advance(t0 + j * period / fine)
        velocity[j] = sim.body.head_frame_velocity(sim.solver)
        f = sim.fields()
        for k in fields:
            fields[k][j] = f[k]
    out = {k: _low_pass(x, spec.phases) for k, x in (("velocity", velocity), *fields.items())}
    phase = np.exp(-2j * np.pi * np.arange(spec.phases) / spec.phases)
    mode = phase @ out["gamma"] / spec.phases
    landed, start = (_switch_responses(spec, params, model) if switches
                     else (np.zeros((0, m)), np.zeros((0, m))))
    return {**out, "period": np.array(period), "cycle_period": np.array(cycle.period),
            "mode": mode, "switch_gamma": landed, "switch_start": start}


#: base-cycle snapshots the isochron calibration switches from (half a period: the beat's
#: γ → −γ symmetry repeats the phase response every half period)
SWITCH_SNAPSHOTS = (0, 2, 4, 6)


def _switch_responses(spec: TableSpec, params: SwimmerParams,
                      model: str) -> tuple[np.ndarray, np.ndarray]:
    """γ (S, m) ``switch_time`` τ after switching ``model``'s base-cycle snapshots
    SWITCH_SNAPSHOTS to ``params``, and γ (S, m) of those snapshots at the switch -- empty
    (0, m) for the table's own model, whose snapshot k is φ = k/16 by the phase convention
    (both empty without calibration)."""
    from ..envs.limit_cycle import limit_cycle
    from ..simulation import Simulation
    empty = np.zeros((0, spec.points))
    if spec.switch_time == 0:
        return empty, empty
    base = limit_cycle(model, spec.params, spec.options(), settle=spec.settle)
    out, start = [], []
    for k in SWITCH_SNAPSHOTS:
        sim = Simulation.restore(base.snapshots[k])
        start.append(sim.fields()["gamma"])
        sim.set_params(params)
        sim.advance(sim.t + spec.switch_time)
        out.append(sim.fields()["gamma"])
    return np.array(out), (empty if model == spec.model else np.array(start))


def _refined_period(sim, estimate: float, window: float = 0.08, samples: int = 81) -> float:
    """The return time of ``sim``'s state (on its cycle) near ``estimate``, τ.

    The cached cycles' period comes from a spectral peak over a few periods (error ~1e-3);
    tabulating one period with it would leave a seam at φ = 1 and bias the mean velocity.
    Here: the minimum of |γ(t) − γ(t0)|² over t0 + estimate·(1 ± window), refined by a
    parabola through the three samples around it.
    """
    t0 = sim.t
    g0 = sim.fields()["gamma"]
    times = t0 + estimate * np.linspace(1 - window, 1 + window, samples)
    dist = np.empty(samples)
    for i, t in enumerate(times):
        sim.advance(t)
        dist[i] = np.sum((sim.fields()["gamma"] - g0) ** 2)
    i = int(np.clip(np.argmin(dist), 1, samples - 2))
    d0, d1, d2 = dist[i - 1:i + 2]
    h = times[1] - times[0]
    shift = 0.5 * h * (d0 - d2) / (d0 - 2 * d1 + d2) if d0 - 2 * d1 + d2 > 0 else 0.0
    return float(times[i] - t0 + shift)


def _low_pass(samples: np.ndarray, phases: int) -> np.ndarray:
    """Periodic samples (F, …) → (phases, …) samples of their Fourier series truncated to
    harmonics < phases/2."""
    coef = np.fft.rfft(samples, axis=0) / samples.shape[0]
    keep = np.zeros((phases // 2 + 1,) + coef.shape[1:], complex)
    keep[:phases // 2] = coef[:phases // 2]
    return np.fft.irfft(keep * phases, n=phases, axis=0)


def _point_id(spec: TableSpec, index: tuple[int, int, int]) -> str:
    blob = json.dumps({"table": spec.key(), "index": list(map(int, index))})
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _execute_point(spec_dict: dict, index: tuple[int, int, int], store_path: str) -> dict:
    """Dask task: build one grid point, write its arrays into the store, return its record."""
    from ..sweeps.store import SweepStore, atomic_write
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    spec = TableSpec.from_dict(spec_dict)
    a, c, v = (ax[i] if i != REFERENCE else 0.0 for ax, i in zip(spec.axes(), index))
    run_id = _point_id(spec, index)
    record = {"run_id": run_id, "index": list(map(int, index)), "a": float(a), "c": float(c),
              "v": float(v), "table_key": spec.key()}
    start = time.perf_counter()
    try:
        arrays = (build_point(spec, a, c, 0.0, model=spec.viscosity_model, switches=False)
                  if index[2] == REFERENCE else build_point(spec, a, c, v))
        atomic_write(_point_file(SweepStore(store_path), run_id),
                     lambda tmp: np.savez(tmp, **arrays))
        record.update(status="completed", failure_reason="", period=float(arrays["period"]))
    except Exception as exc:  # noqa: BLE001 -- a record says why; the build goes on
        record.update(status="failed", failure_reason=f"{type(exc).__name__}: {exc}")
    record["wall_time_s"] = time.perf_counter() - start
    return record


def _point_file(store, run_id: str) -> str:
    return os.path.join(store.path, "arrays", run_id + ".npz")


def _indices(spec: TableSpec) -> list[tuple[int, int, int]]:
    return [(i, j, k) for i in range(spec.n_activity) for j in range(spec.n_asymmetry)
            for k in range(spec.n_viscosity)]


def _build_indices(spec: TableSpec) -> list[tuple[int, int, int]]:
    """The grid points and (with a viscosity model) the reference points (i, j, REFERENCE)."""
    refs = ([(i, j, REFERENCE) for i in range(spec.n_activity)
             for j in range(spec.n_asymmetry)] if spec.viscosity_model else [])
    return _indices(spec) + refs


def build_tables(spec: TableSpec, store_path: str, out: str | None = None, *,
                 scheduler: str | None = None, workers: int = 1, progress: bool = False,
                 log: Callable[[str], None] = print) -> dict:
    """Build every grid point of ``spec`` missing from the store at ``store_path`` (Dask,
    resumable), then assemble the table into ``out`` (default: the cache folder).

    Returns a summary: points, already done, computed, failed, wall time, output path, key.
    """
    from ..sweeps.dask_driver import client_for
    from ..sweeps.store import SweepStore
    store = SweepStore(store_path)
    store.remove_stale_temporaries()
    store.write_spec({"phase_table": spec.as_dict(), "key": spec.key()})
    done = store.done_ids()
    todo = [ix for ix in _build_indices(spec) if _point_id(spec, ix) not in done]
    total = len(_build_indices(spec))
    log(f"{total} points (grid and references), {total - len(todo)} already in {store.path}, "
        f"{len(todo)} to compute")
    start = time.perf_counter()
    if todo:
        from distributed import as_completed
        with client_for(scheduler, workers) as client:
            futures = [client.submit(_execute_point, spec.as_dict(), ix, store.path,
                                     pure=False, key=f"phase-{_point_id(spec, ix)}")
                       for ix in todo]
            finished = as_completed(futures)
            if progress:
                from tqdm.auto import tqdm
                finished = tqdm(finished, total=len(futures), unit="point")
            for future in finished:
                store.write_record(future.result())
    failed = [r for r in store.records()
              if r.get("table_key") == spec.key() and r["status"] != "completed"]
    summary = {"points": len(_build_indices(spec)), "computed": len(todo),
               "already_done": len(_build_indices(spec)) - len(todo), "failed": len(failed),
               "build_wall_s": time.perf_counter() - start, "key": spec.key()}
    if failed:
        summary["failures"] = [(r["index"], r["failure_reason"]) for r in failed]
        raise RuntimeError(f"phase table: {len(failed)} grid points failed: "
                           f"{summary['failures'][:3]}")
    path = Path(out) if out else cache_path(spec)
    tables = assemble(spec, {ix: dict(np.load(_point_file(store, _point_id(spec, ix))))
                             for ix in _build_indices(spec)})
    tables.save(path)
    summary.update(path=str(path), bytes=path.stat().st_size)
    return summary


# -- the assembled table -----------------------------------------------------------------
@dataclass(frozen=True)
class PhaseTables:
    """An assembled table (see the module docstring for the arrays and the phase convention)."""

    spec: TableSpec
    velocity: np.ndarray        # (na, nc, nv, M, 3) float64
    gamma: np.ndarray           # (na, nc, nv, M, m) float32
    n_plus: np.ndarray
    n_minus: np.ndarray
    period: np.ndarray          # (na, nc, nv) float64
    snapshot_phase: np.ndarray  # (na, nc, nv) float64
    cycle_period: np.ndarray    # (na, nc, nv): the cached cycle's period estimate (snapshot spacing × 16)
    #: (na, nc, nv): isochron offset o, periods; the samples are looked up at ψ = φ + o
    isochron_offset: np.ndarray | None = None

    @property
    def key(self) -> str:
        return self.spec.key()

    def save(self, path: str | Path) -> None:
        """Write to ``path`` (.npz, atomically)."""
        from ..sweeps.store import atomic_write
        header = json.dumps({"format": FORMAT, "key": self.key, "spec": self.spec.as_dict()},
                            sort_keys=True)
        arrays = {"header": np.array(header), "velocity": self.velocity,
                  **{f"{name}.{part}": value for name in FIELD_NAMES
                     for part, value in field_codec.encode(getattr(self, name)).items()},
                  "period": self.period, "snapshot_phase": self.snapshot_phase,
                  "cycle_period": self.cycle_period,
                  "isochron_offset": (np.zeros(self.period.shape) if self.isochron_offset is None
                                      else self.isochron_offset)}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write(str(path), lambda tmp: np.savez_compressed(tmp, **arrays))

    def snapshot_phases(self, index: tuple[int, int, int], snapshots: int = 16) -> np.ndarray:
        """Phase φ of each of the ``snapshots`` cached limit-cycle snapshots of grid point
        ``index``, shape (snapshots,) (for the base point: k / snapshots up to the ~1e-3
        relative error of the cached cycle's period, by which the snapshots are spaced)."""
        spacing = self.cycle_period[index] / self.period[index] / snapshots
        return np.mod(self.snapshot_phase[index] + np.arange(snapshots) * spacing, 1.0)

    def base_index(self) -> tuple[int, int, int]:
        """Grid index of the base control (actions 0)."""
        s = self.spec
        return (s.n_activity // 2, s.n_asymmetry // 2, s.n_viscosity // 2)


def _shift(samples: np.ndarray, delta: float) -> np.ndarray:
    """Periodic samples (M, …) of f(φ') resampled as g(φ) = f(φ + delta) (exact for the
    band-limited interpolant; Nyquist term kept real)."""
    M = samples.shape[0]
    coef = np.fft.rfft(samples, axis=0)
    n = np.arange(coef.shape[0]).reshape((-1,) + (1,) * (samples.ndim - 1))
    rot = np.exp(2j * np.pi * n * delta)
    if M % 2 == 0:
        rot[-1] = np.cos(2 * np.pi * (M // 2) * delta)
    return np.fft.irfft(coef * rot, n=M, axis=0)


def assemble(spec: TableSpec, points: dict[tuple[int, int, int], dict]) -> PhaseTables:
    """Align every cycle's phase to the base cycle's (module docstring), combine the viscosity
    points with their references (X_model(a, c, 0) + X_visc(a, c, v) − X_visc(a, c, 0)) and
    stack them; ``points`` maps :func:`_build_indices` to :func:`build_point` outputs."""
    shape = (spec.n_activity, spec.n_asymmetry, spec.n_viscosity)
    base = (shape[0] // 2, shape[1] // 2, shape[2] // 2)
    ref = points[base]["mode"]
    M, m = spec.phases, spec.points
    names = ("velocity", "gamma", "n_plus", "n_minus")
    aligned, deltas = {}, {}
    for ix, p in points.items():
        # table g(φ) = f(φ' = φ + delta) has mode e^{2πi delta}·mode_f ∥ the base mode
        deltas[ix] = 0.0 if ix == base else -float(np.angle(np.vdot(ref, p["mode"]))) / (2 * np.pi)
        aligned[ix] = {k: _shift(p[k], deltas[ix]) for k in names}
    velocity = np.empty(shape + (M, 3))
    out = {k: np.empty(shape + (M, m), np.float32) for k in names[1:]}
    period = np.empty(shape)
    cycle_period = np.empty(shape)
    snap = np.empty(shape)
    v_axis = spec.axes()[2]
    for ix in _indices(spec):
        p, series = points[ix], aligned[ix]
        period[ix] = float(p["period"])
        cycle_period[ix] = float(p["cycle_period"])
        if spec.point_model(v_axis[ix[2]]) != spec.model:
            own, at_base = (ix[0], ix[1], base[2]), (ix[0], ix[1], REFERENCE)
            series = {k: aligned[own][k] + series[k] - aligned[at_base][k] for k in names}
            scale = float(points[own]["period"]) / float(points[at_base]["period"])
            period[ix] *= scale
            cycle_period[ix] *= scale   # keeps the spacing of this cycle's own snapshots
        velocity[ix] = series["velocity"]
        for k in out:
            out[k][ix] = series[k]
        snap[ix] = np.mod(-deltas[ix], 1.0)   # snapshot 0 is φ' = 0, i.e. φ = −delta
    out = {k: field_codec.quantise(v) for k, v in out.items()}   # what the file holds
    tables = PhaseTables(spec, velocity, out["gamma"], out["n_plus"], out["n_minus"], period,
                         snap, cycle_period)
    if spec.switch_time == 0:
        return tables
    # Isochron calibration: the mode-aligned phase is not the beat's asymptotic phase.  After
    # a switch base → u the beat settles at a phase offset from the model's (measured: up to
    # ~0.2 of a period at the activity bounds); o(u) is the mean offset of switches from
    # SWITCH_SNAPSHOTS, so that the model lands where the mechanics do.
    offsets = _isochron_offsets(tables, {ix: points[ix]["switch_gamma"] for ix in _indices(spec)},
                                {ix: points[ix].get("switch_start", np.zeros((0, m)))
                                 for ix in _indices(spec)})
    # The samples stay mode-aligned (neighbouring cycles blend in phase); the model looks
    # them up at ψ = φ + o(ũ), so a snapshot at table phase ψ_s has model phase ψ_s − o.
    snap = np.mod(snap - offsets, 1.0)
    return PhaseTables(spec, velocity, out["gamma"], out["n_plus"], out["n_minus"], period,
                       snap, cycle_period, offsets)


def _cycle_gamma(tables: PhaseTables, u: np.ndarray, resolution: int) -> np.ndarray:
    """γ (resolution, m) of the table's cycle at normalised control u (3,) at phases
    k / resolution."""
    from .swimmer import PhaseSwimmers
    shapes = PhaseSwimmers(tables, resolution)
    shapes.effective[:] = u
    shapes.phase[:] = np.arange(resolution) / resolution
    return shapes.fields(np.arange(tables.spec.points))["gamma"]


def _project(cycle: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Phases (S,) of the states γ (S, m) on a cycle sampled as ``cycle`` (R, m)."""
    grid = np.arange(cycle.shape[0]) / cycle.shape[0]
    return np.array([_refine_min(grid, np.sum((cycle - g) ** 2, axis=1)) for g in gamma])


def _isochron_offsets(tables: PhaseTables, landed: dict, starts: dict) -> np.ndarray:
    """o(u) (na, nc, nv): circular mean of (projected phase of the landed γ on cycle u) −
    (the phase model's phase after the same switch); 0 at the base point.  The model starts
    at φ = k/16 for switches of the table's model (snapshot k, the phase convention) and at the
    projected phase of the base snapshots γ ``starts[ix]`` (S, m) where they are given (the
    viscosity model's own base cycle)."""
    from .fidelity import physical
    from .swimmer import PhaseSwimmers
    spec = tables.spec
    S = len(SWITCH_SNAPSHOTS)
    offsets = np.zeros(tables.period.shape)
    resolution = 1024
    base_cycle = _cycle_gamma(tables, np.zeros(3), resolution)
    for ix in _indices(spec):
        if ix == tables.base_index():
            continue
        u = np.array([ax[i] for ax, i in zip(spec.axes(), ix)])
        start = (_project(base_cycle, starts[ix]) if len(starts[ix])
                 else np.array(SWITCH_SNAPSHOTS) / 16.0)
        model = PhaseSwimmers(tables, S, shape_velocity=0.0)
        model.reset(np.ones(S, bool), start, np.zeros((S, 3)))
        model.step(physical(tables, np.tile(u, (S, 1))), spec.switch_time)
        diff = _project(_cycle_gamma(tables, u, resolution), landed[ix]) - model.phase
        offsets[ix] = np.angle(np.mean(np.exp(2j * np.pi * diff))) / (2 * np.pi)
    return offsets


def _refine_min(grid: np.ndarray, dist: np.ndarray) -> float:
    """Periodic argmin of dist over the uniform grid, refined by a parabola."""
    i = int(np.argmin(dist))
    d0, d1, d2 = dist[i - 1], dist[i], dist[(i + 1) % dist.size]
    h = grid[1] - grid[0]
    curv = d0 - 2 * d1 + d2
    return float(grid[i] + (0.5 * h * (d0 - d2) / curv if curv > 0 else 0.0))


def cache_path(spec: TableSpec) -> Path:
    """Where a table built for ``spec`` is cached (beside the cached limit cycles)."""
    from ..envs.limit_cycle import cache_dir
    return cache_dir() / "phase" / f"{spec.model}-{spec.key()}.npz"


def _rebuild_hint(spec: TableSpec) -> str:
    return ("rebuild it with `flagella-gym phase-tables` (Python: "
            "flagella_gym.phase.build_tables(spec, store_path)) for the spec you need")


def load_tables(path: str | Path, spec: TableSpec | None = None) -> PhaseTables:
    """Read a table; if ``spec`` is given it must be the spec the table was built from.

    Raises:
        StaleTableError: wrong format version, a header whose key does not match its own spec
            (edited or corrupted), or a table built from another spec than ``spec``.
    """
    with np.load(path) as data:
        header = json.loads(str(data["header"]))
        if header.get("format") != FORMAT:
            raise StaleTableError(f"phase table {path}: format {header.get('format')!r}, this "
                                  f"version reads format {FORMAT}; {_rebuild_hint(spec)}")
        stored = TableSpec.from_dict(header["spec"])
        if stored.key() != header["key"]:
            raise StaleTableError(f"phase table {path}: its key {header['key']} does not match "
                                  f"its own header (edited or corrupted); {_rebuild_hint(spec)}")
        if spec is not None and spec.key() != stored.key():
            asked, held = spec.as_dict(), stored.as_dict()
            diff = {k: (asked.get(k), held.get(k)) for k in sorted(asked.keys() | held.keys())
                    if asked.get(k) != held.get(k)}
            raise StaleTableError(f"phase table {path} was built from another spec "
                                  f"(asked, stored): {diff}; {_rebuild_hint(spec)}")
        arrays = {k: data[k] for k in ("velocity", "period", "snapshot_phase", "cycle_period",
                                       "isochron_offset")}
        for name in FIELD_NAMES:
            arrays[name] = field_codec.decode({part: data[f"{name}.{part}"] for part in
                                               ("levels", "lo", "hi", "shape")})
    shape = (stored.n_activity, stored.n_asymmetry, stored.n_viscosity)
    for k in ("velocity", "gamma", "n_plus", "n_minus"):
        if arrays[k].shape[:4] != shape + (stored.phases,):
            raise StaleTableError(f"phase table {path}: {k} has shape {arrays[k].shape}, its "
                                  f"header says {shape + (stored.phases,)}")
    return PhaseTables(stored, **arrays)


#: tables already read by default_tables/tables_for, by (path, modification time): one object
#: per file, so every model on it shares the derived lookup arrays (phase.swimmer)
_LOADED: dict[tuple[str, float], PhaseTables] = {}


def _load_shared(path: Path, spec: TableSpec | None = None) -> PhaseTables:
    key = (str(Path(path).resolve()), Path(path).stat().st_mtime)
    tables = _LOADED.get(key)
    if tables is None:
        tables = _LOADED[key] = load_tables(path)
    if spec is not None and tables.key != spec.key():
        load_tables(path, spec)  # raises the StaleTableError that says what differs
    return tables


def default_tables(spec: TableSpec | None = None) -> PhaseTables:
    """The table for ``spec`` (default: the shipped one): the shipped file if it matches,
    else a cached build; raises :class:`StaleTableError` saying what to run if neither exists."""
    spec = spec or default_spec()
    if DEFAULT_TABLE.exists():
        shipped = _load_shared(DEFAULT_TABLE)
        if shipped.key == spec.key():
            return shipped
    path = cache_path(spec)
    if path.exists():
        return _load_shared(path, spec)
    raise StaleTableError(f"no phase table for this spec (key {spec.key()}): neither the "
                          f"shipped {DEFAULT_TABLE.name} nor {path} matches; "
                          f"{_rebuild_hint(spec)}")


def covers(tables: PhaseTables, spec: TableSpec) -> bool:
    """Whether ``tables`` can stand for a table built from ``spec``: same model, base
    parameters, nodes and tolerance, and control ranges at least as wide (the model takes
    physical controls, so a wider grid serves a narrower env; a one-point viscosity axis means
    the table does not depend on Sp -- exact for the decoupled model only), and the same
    viscosity model (a table with a chemoEH viscosity axis never stands for one without)."""
    t = tables.spec
    same = ("model", "params", "points", "rtol", "settle", "phases", "relaxation",
            "phase_relaxation", "switch_time", "viscosity_model")
    if any(getattr(t, k) != getattr(spec, k) for k in same):
        return False
    if t.activity_span < spec.activity_span - 1e-12 or \
            t.max_curvature < spec.max_curvature - 1e-12:
        return False
    if t.n_viscosity == 1:
        return t.model == "decoupled" or spec.n_viscosity == 1
    return t.viscosity_span >= spec.viscosity_span - 1e-12


def tables_for(spec: TableSpec, *, build: bool = False, workers: int = 1,
               log: Callable[[str], None] = print) -> PhaseTables:
    """A table that serves ``spec``: the shipped one or a cached one if it :func:`covers` it,
    else (``build=True``) one built into the cache (resumable store beside it), else
    :class:`StaleTableError` with the command that builds it."""
    candidates = [DEFAULT_TABLE] if DEFAULT_TABLE.exists() else []
    folder = cache_path(spec).parent
    if folder.exists():
        candidates += sorted(folder.glob("*.npz"))
    for path in candidates:
        try:
            tables = _load_shared(path)
        except StaleTableError:
            continue  # an old table in the cache: never used, rebuilt on demand
        if covers(tables, spec):
            return tables
    if not build:
        raise StaleTableError(
            f"no phase table serves these parameters (key {spec.key()}); build one with: "
            f"flagella-gym phase-tables --store {folder / ('store-' + spec.key())} "
            f"--out {cache_path(spec)} {_flags(spec)} (base parameters other than the "
            f"default: flagella_gym.phase.tables.tables_for(spec, build=True))")
    build_tables(spec, str(folder / f"store-{spec.key()}"), str(cache_path(spec)),
                 workers=workers, log=log)
    return _load_shared(cache_path(spec), spec)


def _flags(spec: TableSpec) -> str:
    names = ("model", "points", "activity_span", "viscosity_span", "max_curvature",
             "n_activity", "n_asymmetry", "n_viscosity", "phases", "viscosity_model")
    return " ".join(f"--{n.replace('_', '-')} {getattr(spec, n) or 'none'}" for n in names)
