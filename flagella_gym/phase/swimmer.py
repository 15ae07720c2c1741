"""The phase-reduced swimmer: N swimmers on the manifold of limit cycles, stepped as arrays.

State per swimmer: the lab pose (x0, y0, θ0) of the base, the beat phase φ ∈ [0, 1) and two
*effective controls* ũ, ũ_φ ∈ [-1, 1]³ (normalised grid coordinates (a, c, v), see
:class:`~flagella_gym.phase.table_spec.TableSpec`): the cycle the beat's shape currently looks like
and the one that sets its phase speed.  After the control u changes, the beat takes several τ to
settle on the new cycle; the model lets them relax to u at first order, per axis,

    dũ_k/dt = (u_k − ũ_k) / τ_k,      dũ_φ,k/dt = (u_k − ũ_φ,k) / τ_φ,k,      dφ/dt = 1/T(ũ_φ)

(τ, τ_φ from the table's spec: measured step responses of the mechanistic model; where the
spec gives ``falling_relaxation``, a control relaxing downwards (u_k < ũ_k) uses those times
instead -- chemoEH's beat takes a higher Sp within a beat but a lower one over several).
The shape is taken on the cycle family at the table phase ψ = φ + o(ũ), where o is the
isochron offset (:func:`~flagella_gym.phase.assembly.assemble`): γ(s, t) = Γ(s; ψ, ũ).  The rigid-body velocity
is the decoupled model's balance A(Γ) applied to the rate of change of that shape, which is
linear in γ_t = Γ_ψ ψ̇ + Γ_ũ ũ̇:

    V = T(ũ) ψ̇ V_cycle(ψ, ũ) + Σ_k W_k(ψ, ũ) ũ̇_k,      ψ̇ = 1/T(ũ_φ) + ∇o·ũ̇

(V_cycle = A(Γ) Γ_ψ / T from the tables; W_k = A(Γ)·∂Γ/∂ũ_k, the motion a shape change alone
causes -- e.g. the head turning while the mean curvature follows a new C; computed once per
table).  On a cycle (ũ = ũ_φ = u) this is V_cycle exactly.  The pose is integrated with the
decoupled model's trapezoid rule on sub-steps of ``substep`` τ.

Interpolation: periodic Catmull-Rom cubic in φ (C¹), multilinear over the control grid (C⁰: no
jumps in velocity across grid cells).

Controls are physical (μa, Sp, C); :meth:`PhaseSwimmers.normalise` maps them to grid
coordinates (a ValueError if outside the table).  Everything is float64 numpy/numba, no Python
loop over swimmers: the same inputs give the same outputs bit for bit.
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numba
import numpy as np

from .._numba_cache import serial_first as _serial_first
from ..physics.rigid_body import _one, body_vector
from .table import PhaseTables

__all__ = ["PhaseSwimmers", "shape_velocity_table"]

#: relaxation times τ_k (τ) of the effective control per axis (activity, asymmetry,
#: viscosity) and of the one that sets the phase speed dφ/dt = 1/T(ũ_φ): the table spec's
#: (TableSpec.relaxation, .phase_relaxation), used unless given
CONTROL_NAMES = ("mu_a", "sp", "curvature")


def shape_velocity_table(tables: PhaseTables) -> np.ndarray:
    """W (na, nc, nv, M, 3 axes, 3): head-frame (U_x, U_y, Ω) per unit rate of each normalised
    control at fixed phase, from the decoupled balance A(Γ) applied to ∂Γ/∂ũ_k (central
    differences on the grid, one-sided at its edges; 0 along a one-point axis)."""
    spec = tables.spec
    body = body_vector(spec.params)
    gamma = tables.gamma.astype(np.float64)
    shape = gamma.shape[:4]
    out = np.zeros(shape + (3, 3))
    axes = spec.axes()
    for k in range(3):
        n = gamma.shape[k]
        if n == 1:
            continue
        step = axes[k][1] - axes[k][0]
        d = np.gradient(gamma, step, axis=k)
        _apply_body(gamma.reshape(-1, gamma.shape[-1]), d.reshape(-1, gamma.shape[-1]),
                    body, out[..., k, :].reshape(-1, 3))
    return out


@numba.njit(cache=True)
def _apply_body(gamma, rate, body, out):  # pragma: no cover - compiled
    for i in range(gamma.shape[0]):
        out[i] = _one(gamma[i], rate[i], 0.0, body[0], body[1], body[2], body[3], body[4])


#: resampling factors of the phase samples held in memory (see PhaseSwimmers.__init__)
_OVERSAMPLE_VELOCITY = 4
_OVERSAMPLE_FIELDS = 2


def _upsample(samples: np.ndarray, factor: int) -> np.ndarray:
    """Periodic samples along axis 3 (…, M, …) → (…, factor·M, …) of the same band-limited
    Fourier series (float64)."""
    M = samples.shape[3]
    coef = np.fft.rfft(samples.astype(np.float64), axis=3)
    if M % 2 == 0:   # split the Nyquist term evenly so the series stays real and symmetric
        coef[:, :, :, -1] *= 0.5
    pad = [(0, 0)] * samples.ndim
    pad[3] = (0, (factor * M) // 2 + 1 - coef.shape[3])
    return np.fft.irfft(np.pad(coef, pad) * factor, n=factor * M, axis=3)


#: derived lookup arrays per (tables object, shape-velocity gain), shared read-only by every
#: PhaseSwimmers on the same tables (a vector env of many single envs must not hold ~15 MB each)
_DERIVED: dict[tuple[int, float], tuple[weakref.ref, dict[str, np.ndarray]]] = {}


def _derived(tables: PhaseTables, gain: float) -> dict[str, np.ndarray]:
    """The model's lookup arrays for ``tables`` (computed once per tables object and gain)."""
    key = (id(tables), gain)
    hit = _DERIVED.get(key)
    if hit is not None and hit[0]() is tables:
        return hit[1]
    w = gain * shape_velocity_table(tables) if gain else np.zeros(
        tables.velocity.shape[:4] + (3, 3))
    # one block of 12 numbers per (grid point, phase): V_cycle (3) then W (3 × 3).  The
    # tables keep harmonics up to M/2 (the velocity has a few % near there), which a cubic
    # on M samples would misrepresent: resample the band-limited series finer.
    vel = np.concatenate([tables.velocity, w.reshape(w.shape[:4] + (9,))], axis=-1)
    fields = np.stack([tables.gamma, tables.n_plus, tables.n_minus], axis=-1)
    out = {"vel": np.ascontiguousarray(_upsample(vel, _OVERSAMPLE_VELOCITY)),
           # per grid point: isochron offset o, its gradient over (a, c, v), frequency 1/T
           "aux": np.ascontiguousarray(_aux_table(tables)),
           "fields": np.ascontiguousarray(_upsample(fields.astype(np.float64),
                                                    _OVERSAMPLE_FIELDS))}
    for k in list(_DERIVED):   # forget tables that are gone
        if _DERIVED[k][0]() is None:
            del _DERIVED[k]
    _DERIVED[key] = (weakref.ref(tables), out)
    return out


#: sensor layouts whose own field table _sensor_table keeps per tables object (an env has one)
_SENSOR_LAYOUTS = 4


def _sensor_table(derived: dict, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(table, nodes) to look the fields at nodes ``idx`` (K,) up in: the fields at those
    nodes only, (na, nc, nv, M', K, 3) contiguous, with nodes = 0…K−1 -- a swimmer's 32 taps
    then read 3K adjacent numbers each instead of K scattered ones (the full table, ~38 MB,
    does not stay in cache) -- or, for many nodes or layouts, the full table and ``idx``.
    Same numbers either way."""
    key = ("sensors", idx.tobytes())
    hit = derived.get(key)
    if hit is not None:
        return hit
    full = derived["fields"]
    if 2 * idx.size > full.shape[4] or sum(
            1 for k in derived if isinstance(k, tuple)) >= _SENSOR_LAYOUTS:
        return full, idx
    derived[key] = (np.ascontiguousarray(full[:, :, :, :, idx]),
                    np.arange(idx.size, dtype=np.int64))
    return derived[key]


def _aux_table(tables: PhaseTables) -> np.ndarray:
    """(na, nc, nv, 5): isochron offset o (periods), ∂o/∂(a, c, v), frequency 1/T (1/τ)."""
    o = (np.zeros(tables.period.shape) if tables.isochron_offset is None
         else tables.isochron_offset.astype(np.float64))
    out = np.zeros(o.shape + (5,))
    out[..., 0] = o
    for k, axis in enumerate(tables.spec.axes()):
        if axis.size > 1:
            out[..., 1 + k] = np.gradient(o, axis[1] - axis[0], axis=k)
    out[..., 4] = 1.0 / tables.period
    return out


def _times(name: str, value) -> np.ndarray:
    value = np.asarray(value, float)
    if value.shape != (3,) or not np.all(np.isfinite(value)) or not np.all(value > 0):
        raise ValueError(f"{name} must be 3 finite times in (0, inf) τ (activity, asymmetry, "
                         f"viscosity), got {value!r}")
    return value


#: swimmers from which :meth:`PhaseSwimmers.fields` looks them up on all threads
_FIELDS_PARALLEL_FROM = 128


class PhaseSwimmers:
    """N phase-reduced swimmers (module docstring).

    Args:
        tables: the limit-cycle tables.
        n: number of swimmers (≥ 1).
        relaxation: τ_k of (activity, asymmetry, viscosity), each > 0, τ (default: the
            table spec's, with which its phases were calibrated).
        phase_relaxation: the same for the control that sets the phase speed.
        falling_relaxation: τ_k of both while a control falls (u_k < ũ_k) (default: the
            table spec's; None there: ``relaxation`` and ``phase_relaxation`` both ways).
        substep: pose/phase integration sub-step, τ, in (0, 0.5].
        shape_velocity: gain of the shape-change velocity W·ũ̇ (1: the decoupled balance).
        parallel: step the swimmers on all numba threads (same results bit for bit).
    """

    def __init__(self, tables: PhaseTables, n: int, *,
                 relaxation: tuple[float, float, float] | None = None,
                 phase_relaxation: tuple[float, float, float] | None = None,
                 falling_relaxation: tuple[float, float, float] | None = None,
                 substep: float = 0.1, shape_velocity: float = 1.0, parallel: bool = False):
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n must be an integer in [1, inf), got {n!r}")
        # the table's phases are calibrated with its spec's constants (TableSpec.switch_time)
        relaxation = _times("relaxation", tables.spec.relaxation if relaxation is None
                            else relaxation)
        phase_relaxation = _times("phase_relaxation", tables.spec.phase_relaxation
                                  if phase_relaxation is None else phase_relaxation)
        falling = (tables.spec.falling_relaxation if falling_relaxation is None
                   else falling_relaxation)
        falling = None if falling is None else _times("falling_relaxation", falling)
        if not (math.isfinite(shape_velocity) and shape_velocity >= 0):
            raise ValueError(f"shape_velocity must be a gain in [0, inf), got {shape_velocity!r}")
        if not (0.0 < substep <= 0.5):
            raise ValueError(f"substep must be in (0, 0.5] τ, got {substep!r}")
        self.tables = tables
        self.n = int(n)
        self.relaxation = relaxation
        self.phase_relaxation = phase_relaxation
        self.falling_relaxation = falling
        self._tau, self._tau_phase = self._relaxation_rows()
        self.substep = float(substep)
        self.parallel = bool(parallel)
        self._kernel = _step_parallel if parallel else _step
        spec = tables.spec
        self._gain = float(shape_velocity)
        derived = _derived(tables, self._gain)
        self._vel, self._aux, self._fields = derived["vel"], derived["aux"], derived["fields"]
        self._shape = np.array(tables.velocity.shape[:3], np.int64)
        self._spans = np.log([spec.activity_span, spec.viscosity_span])
        self.pose = np.zeros((n, 3))
        self.phase = np.zeros(n)
        self.effective = np.zeros((n, 3))
        self.effective_phase = np.zeros((n, 3))
        self.t = np.zeros(n)

    # -- controls ----------------------------------------------------------------------
    def normalise(self, controls: np.ndarray) -> np.ndarray:
        """Physical controls (N, 3) = (μa, Sp, C) → grid coordinates (N, 3) = (a, c, v).

        Raises ValueError if a control is not finite or outside the table's range (a one-point
        axis accepts any value: the table does not depend on it)."""
        controls = np.asarray(controls, float)
        if controls.shape != (self.n, 3):
            raise ValueError(f"controls must have shape ({self.n}, 3) = (mu_a, sp, curvature) "
                             f"per swimmer, got {controls.shape}")
        if not np.all(np.isfinite(controls)):
            raise ValueError("controls must be finite")
        spec = self.tables.spec
        if np.any(controls[:, 0] <= 0) or np.any(controls[:, 1] <= 0):
            raise ValueError("controls: mu_a and sp must be in (0, inf)")
        out = np.empty((self.n, 3))
        out[:, 0] = np.log(controls[:, 0] / spec.params.mu_a) / self._spans[0]
        out[:, 1] = controls[:, 2] / spec.max_curvature
        out[:, 2] = np.log(controls[:, 1] / spec.params.sp) / self._spans[1]
        out[:, self._shape == 1] = 0.0      # a one-point axis: the table does not depend on it
        if np.abs(out).max() > 1.0 + 1e-9:
            self._refuse(controls, out)
        return np.clip(out, -1.0, 1.0)

    def _refuse(self, controls: np.ndarray, out: np.ndarray) -> None:
        """ValueError naming the first control outside the table's range."""
        spec = self.tables.spec
        limits = {"mu_a": (spec.params.mu_a / spec.activity_span,
                           spec.params.mu_a * spec.activity_span),
                  "curvature": (-spec.max_curvature, spec.max_curvature),
                  "sp": (spec.params.sp / spec.viscosity_span,
                         spec.params.sp * spec.viscosity_span)}
        for k, name in enumerate(("mu_a", "curvature", "sp")):
            bad = np.abs(out[:, k]) > 1.0 + 1e-9
            if np.any(bad):
                raise ValueError(f"controls: {name} must be in [{limits[name][0]:.6g}, "
                                 f"{limits[name][1]:.6g}] (the table's range), got "
                                 f"{controls[bad, CONTROL_NAMES.index(name)][0]!r}")

    # -- state -------------------------------------------------------------------------
    def reset(self, mask: np.ndarray, phase: np.ndarray, pose: np.ndarray,
              controls: np.ndarray | None = None) -> None:
        """Start the swimmers where ``mask`` (N,) is true on the limit cycle of ``controls``
        (N, 3) physical (default: the base control) at phase ``phase`` (N,) (φ = k/16 is the
        base cycle's cached snapshot k), base pose ``pose`` (N, 3) = (x0, y0, θ0); t = 0."""
        mask = np.asarray(mask, bool)
        if mask.shape != (self.n,):
            raise ValueError(f"mask must have shape ({self.n},), got {mask.shape}")
        phase = np.asarray(phase, float)
        pose = np.asarray(pose, float)
        if phase.shape != (self.n,) or not np.all(np.isfinite(phase)):
            raise ValueError(f"phase must be finite with shape ({self.n},), got {phase.shape}")
        if pose.shape != (self.n, 3) or not np.all(np.isfinite(pose)):
            raise ValueError(f"pose must be finite with shape ({self.n}, 3), got {pose.shape}")
        u = np.zeros((self.n, 3)) if controls is None else self.normalise(controls)
        self.phase[mask] = np.mod(phase[mask], 1.0)
        self.pose[mask] = pose[mask]
        self.effective[mask] = u[mask]
        self.effective_phase[mask] = u[mask]
        self.t[mask] = 0.0

    def step(self, controls: np.ndarray, dt: float | np.ndarray,
             active: np.ndarray | None = None) -> None:
        """Hold physical ``controls`` (N, 3) = (μa, Sp, C) for ``dt`` τ (a number, or one per
        swimmer (N,)) on the swimmers where ``active`` (N,) is true (default: all).

        Swimmers sharing a step length are stepped together by one compiled call (one call in
        the usual case of a common dt): a swimmer's result does not depend on the others."""
        self.step_normalised(self.normalise(controls), dt, active)

    def step_normalised(self, u: np.ndarray, dt: float | np.ndarray,
                        active: np.ndarray | None = None) -> None:
        """:meth:`step` with controls already normalised (u (N, 3) from :meth:`normalise`)."""
        if active is None and np.ndim(dt) == 0:     # the common case: one call for all
            if not (math.isfinite(dt) and dt > 0):
                raise ValueError(f"dt must be in (0, inf) τ, got {dt!r}")
            self._step_group(u, float(dt), np.ones(self.n, bool), everyone=True)
            return
        dt = np.broadcast_to(np.asarray(dt, float), (self.n,))
        active = np.ones(self.n, bool) if active is None else np.asarray(active, bool)
        if active.shape != (self.n,):
            raise ValueError(f"active must have shape ({self.n},), got {active.shape}")
        if not np.all(np.isfinite(dt[active]) & (dt[active] > 0)):
            raise ValueError(f"dt must be in (0, inf) τ, got {dt[active]!r}")
        for value in np.unique(dt[active]):
            self._step_group(u, float(value), active & (dt == value))

    def _step_group(self, u: np.ndarray, dt: float, group: np.ndarray,
                    everyone: bool = False) -> None:
        """Advance the swimmers in ``group`` (N,) bool (``everyone``: all of them) by ``dt`` τ
        at normalised controls u."""
        nsub = max(1, int(math.ceil(dt / self.substep - 1e-9)))
        table = self._table()
        if everyone or group.all():
            args = (SwimmerState(self.pose, self.phase, self.effective, self.effective_phase),
                    u, dt, nsub, table)
            if self.parallel:
                _serial_first(_step_parallel, _step, args)
            self._kernel(*args)
            self.t += dt
            return
        idx = np.flatnonzero(group)
        state = SwimmerState(self.pose[idx], self.phase[idx], self.effective[idx],
                             self.effective_phase[idx])
        args = (state, u[idx], dt, nsub, table)
        if self.parallel:
            _serial_first(_step_parallel, _step, args)
        self._kernel(*args)
        self.pose[idx], self.phase[idx] = state.pose, state.phase
        self.effective[idx], self.effective_phase[idx] = state.effective, state.effective_phase
        self.t[idx] += dt

    def _table(self) -> "PhaseTable":
        """The compiled kernels' view of the tables and relaxation times."""
        return PhaseTable(self._vel, self._aux, self._shape, self._tau, self._tau_phase)

    def _relaxation_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """τ and τ_φ as the kernels read them, (2, 3) each: rising, then falling (the rising
        times again without ``falling_relaxation``); made once, not per step."""
        fall = self.falling_relaxation
        return (np.stack([self.relaxation, self.relaxation if fall is None else fall]),
                np.stack([self.phase_relaxation,
                          self.phase_relaxation if fall is None else fall]))

    def fields(self, sensor_index: np.ndarray,
               rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """γ (rad, head frame), n⁺, n⁻ at nodes ``sensor_index`` (K,), each (N, K) -- or
        (k, K) for the swimmers ``rows`` (k,) only."""
        idx = np.asarray(sensor_index, np.int64)
        m = self._fields.shape[-2]
        if idx.ndim != 1 or np.any(idx < 0) or np.any(idx >= m):
            raise ValueError(f"sensor_index must be node indices in [0, {m - 1}], got {idx!r}")
        phase, effective = ((self.phase, self.effective) if rows is None
                            else (self.phase[rows], self.effective[rows]))
        table, nodes = _sensor_table(_derived(self.tables, self._gain), idx)
        out = np.empty((phase.shape[0], idx.size, 3))
        args = (phase, effective, nodes, table, self._aux, self._shape, out)
        # a recorder's few swimmers are less work than waking the threads (the same numbers)
        parallel = self.parallel and phase.shape[0] >= _FIELDS_PARALLEL_FROM
        if parallel:
            _serial_first(_fields_parallel, _fields, args)
        (_fields_parallel if parallel else _fields)(*args)
        return {"gamma": out[..., 0], "n_plus": out[..., 1], "n_minus": out[..., 2]}

    def velocity(self, controls: np.ndarray) -> np.ndarray:
        """Head-frame (U_x, U_y, Ω) (N, 3) now, with ``controls`` (N, 3) applied."""
        u = self.normalise(controls)
        out = np.empty((self.n, 3))
        _velocity_all(SwimmerState(self.pose, self.phase, self.effective, self.effective_phase),
                      u, self._table(), out)
        return out

    def __getstate__(self) -> dict:
        # the compiled kernel and the derived arrays are rebuilt from the tables on load
        state = {k: v for k, v in self.__dict__.items()
                 if k not in ("_kernel", "_vel", "_aux", "_fields", "_tau", "_tau_phase")}
        state["_gain"] = self._gain
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__dict__.setdefault("falling_relaxation", None)   # absent from older pickles
        self._tau, self._tau_phase = self._relaxation_rows()
        self._kernel = _step_parallel if self.parallel else _step
        derived = _derived(self.tables, self._gain)
        self._vel, self._aux, self._fields = derived["vel"], derived["aux"], derived["fields"]

    def get_state(self) -> dict[str, np.ndarray]:
        """Copies of the state arrays (for snapshots and pickling)."""
        return {"pose": self.pose.copy(), "phase": self.phase.copy(),
                "effective": self.effective.copy(),
                "effective_phase": self.effective_phase.copy(), "t": self.t.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for k in ("pose", "phase", "effective", "effective_phase", "t"):
            getattr(self, k)[...] = state[k]


# -- compiled kernels ----------------------------------------------------------------------
class PhaseTable(NamedTuple):
    """What the stepping kernels read, the same for all swimmers (na × nc × nv control grid,
    M' phase samples): ``vel`` (na, nc, nv, M', 12) -- V_cycle (3) then W (3 × 3) per grid
    point and phase --, ``aux`` (na, nc, nv, 5) -- isochron offset o, ∂o/∂(a, c, v),
    frequency 1/T --, the grid ``shape`` (3,) int64, and the relaxation times ``tau``,
    ``tau_phase`` (2, 3) τ of the effective controls: row 0 while a control rises towards its
    target (u_k ≥ ũ_k), row 1 while it falls."""

    vel: np.ndarray
    aux: np.ndarray
    shape: np.ndarray
    tau: np.ndarray
    tau_phase: np.ndarray


class SwimmerState(NamedTuple):
    """The state of N swimmers, updated in place by the stepping kernels: base ``pose``
    (N, 3) = (x0, y0, θ0), beat ``phase`` (N,) ∈ [0, 1), effective controls ``effective`` and
    ``effective_phase`` (N, 3) (normalised grid coordinates)."""

    pose: np.ndarray
    phase: np.ndarray
    effective: np.ndarray
    effective_phase: np.ndarray


class SubSteps(NamedTuple):
    """``nsub`` sub-steps of ``h`` τ, over which an effective control's distance to its
    target shrinks by the factors ``decay`` = e^{−h/τ}, ``decay_phase`` = e^{−h/τ_φ} (2, 3):
    rows as :class:`PhaseTable`'s ``tau``."""

    h: float
    nsub: int
    decay: np.ndarray
    decay_phase: np.ndarray


class Scratch(NamedTuple):
    """One thread's scratch: an interpolated ``vel`` row ``buf`` (12,) and ``aux`` row
    ``abuf`` (5,), the velocities ``before`` and ``after`` a sub-step (3,), and the effective
    controls ``ue``, ``up`` (3,) of the swimmer being stepped."""

    buf: np.ndarray
    abuf: np.ndarray
    before: np.ndarray
    after: np.ndarray
    ue: np.ndarray
    up: np.ndarray


@numba.njit(cache=True, inline="always")
def _axis(x, n):
    """Lower index and weight of grid coordinate x ∈ [-1, 1] on an n-point axis."""
    if n == 1:
        return 0, 0.0
    f = (x + 1.0) * 0.5 * (n - 1)
    if f <= 0.0:
        return 0, 0.0
    i = int(f)
    if i >= n - 1:
        return n - 2, 1.0
    return i, f - i


@numba.njit(cache=True, inline="always")
def _catmull(phase, M):
    """Periodic Catmull-Rom: first sample index and 4 weights at phase ∈ [0, 1)."""
    f = phase * M
    i = int(math.floor(f))
    t = f - i
    t2, t3 = t * t, t * t * t
    w0 = 0.5 * (-t3 + 2.0 * t2 - t)
    w1 = 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0)
    w2 = 0.5 * (-3.0 * t3 + 4.0 * t2 + t)
    w3 = 0.5 * (t3 - t2)
    return i - 1, w0, w1, w2, w3


#: the 8 corners (da, dc, dv) of a grid cell, in the order their weights are summed
_CORNERS = ((0, 0, 0), (0, 0, 1), (0, 1, 0), (0, 1, 1), (1, 0, 0), (1, 0, 1), (1, 1, 0),
            (1, 1, 1))


@numba.njit(cache=True, inline="always")
def _corners(u, shape):  # pragma: no cover - compiled
    """The cell of control u (3,) on the grid ``shape``: its lower indices (ia, ic, iv) and
    the multilinear weights of its 8 corners in :data:`_CORNERS` order (0 where an axis
    weight is 0, so a one-point axis never reads past its end).  No allocation."""
    ia, wa = _axis(u[0], shape[0])
    ic, wc = _axis(u[1], shape[1])
    iv, wv = _axis(u[2], shape[2])
    a0, a1 = 1.0 - wa, wa
    c0, c1 = 1.0 - wc, wc
    v0, v1 = 1.0 - wv, wv
    return ia, ic, iv, (a0 * c0 * v0, a0 * c0 * v1, a0 * c1 * v0, a0 * c1 * v1,
                        a1 * c0 * v0, a1 * c0 * v1, a1 * c1 * v0, a1 * c1 * v1)


@numba.njit(cache=True, inline="always")
def _cell(u, phase, shape, M):  # pragma: no cover - compiled
    """The weights of a lookup at control u on the grid ``shape`` and phase ∈ [0, 1) on M
    periodic samples: lower cell indices (ia, ic, iv), the first phase sample j0 and 32 weights,
    corner c // 4 (in :data:`_CORNERS` order) times Catmull-Rom weight c % 4 of sample
    (j0 + c % 4) mod M.  No allocation."""
    ia, ic, iv, g = _corners(u, shape)
    j0, p0, p1, p2, p3 = _catmull(phase, M)
    return ia, ic, iv, j0, (
        g[0] * p0, g[0] * p1, g[0] * p2, g[0] * p3, g[1] * p0, g[1] * p1, g[1] * p2, g[1] * p3,
        g[2] * p0, g[2] * p1, g[2] * p2, g[2] * p3, g[3] * p0, g[3] * p1, g[3] * p2, g[3] * p3,
        g[4] * p0, g[4] * p1, g[4] * p2, g[4] * p3, g[5] * p0, g[5] * p1, g[5] * p2, g[5] * p3,
        g[6] * p0, g[6] * p1, g[6] * p2, g[6] * p3, g[7] * p0, g[7] * p1, g[7] * p2, g[7] * p3)


@numba.njit(cache=True, inline="always")
def _accumulate(out, w, row):  # pragma: no cover - compiled
    """out[r] += w · row[r] for r < row.size (one corner's, or one sample's, share)."""
    for r in range(row.shape[0]):
        out[r] += w * row[r]


@numba.njit(cache=True)
def _interp(table, phase, u, shape, out):  # pragma: no cover - compiled
    """Multilinear over the grid × Catmull-Rom over phase of table (na, nc, nv, M, q) → out (q,)."""
    M = table.shape[3]
    q = table.shape[4]
    ia, ic, iv, j0, weights = _cell(u, phase, shape, M)
    out[:q] = 0.0
    for c in range(32):
        if weights[c] != 0.0:
            da, dc, dv = _CORNERS[c // 4]
            _accumulate(out, weights[c], table[ia + da, ic + dc, iv + dv, (j0 + c % 4) % M])


@numba.njit(cache=True)
def _grid_interp(table, u, shape, out):  # pragma: no cover - compiled
    """Multilinear interpolation of table (na, nc, nv, q) at u → out (q,)."""
    ia, ic, iv, weights = _corners(u, shape)
    out[:table.shape[3]] = 0.0
    for k in range(8):
        if weights[k] != 0.0:
            da, dc, dv = _CORNERS[k]
            _accumulate(out, weights[k], table[ia + da, ic + dc, iv + dv])


@numba.njit(cache=True, inline="always")
def _freq_at(aux, u, shape):  # pragma: no cover - compiled
    """Frequency 1/T (1/τ) of the cycle at u (multilinear; no allocation: inner loop)."""
    ia, ic, iv, weights = _corners(u, shape)
    f = 0.0
    for k in range(8):
        g = weights[k]
        if g == 0.0:
            continue
        da, dc, dv = _CORNERS[k]
        f += g * aux[ia + da, ic + dc, iv + dv, 4]
    return f


@numba.njit(cache=True)
def _scratch(table):  # pragma: no cover - compiled
    """A :class:`Scratch` for lookups in ``table``."""
    return Scratch(np.empty(table.vel.shape[4]), np.empty(table.aux.shape[3]), np.empty(3),
                   np.empty(3), np.empty(3), np.empty(3))


@numba.njit(cache=True)
def _body(vel, aux, shape, tau, phase, ueff, uphase, u, buf, abuf, v):  # pragma: no cover
    """Head-frame velocity v (3,) of a swimmer at phase φ, shape control ueff, phase-speed
    control uphase, target control u (3,) each, from the lookup arrays of a
    :class:`PhaseTable` (``buf``, ``abuf``: a :class:`Scratch`'s).  The shape is Γ(ψ, ũ) with
    ψ = φ + o(ũ) (o: isochron offset), so γ_t = Γ_ψ ψ̇ + Γ_ũ ũ̇ and
    V = T(ũ) V_cycle(ψ, ũ) ψ̇ + Σ W_k ũ̇_k.

    Arrays rather than the NamedTuples: it runs once per sub-step and swimmer, and each array
    read from a NamedTuple argument costs a reference count (a few per cent of the step)."""
    _grid_interp(aux, ueff, shape, abuf)
    psi = phase + abuf[0]
    psi -= math.floor(psi)
    _interp(vel, psi, ueff, shape, buf)
    psidot = _freq_at(aux, uphase, shape)  # 1/T(ũ_φ)
    for k in range(3):
        rate = (u[k] - ueff[k]) / tau[0 if u[k] >= ueff[k] else 1, k]
        psidot += abuf[1 + k] * rate
    scale = psidot / abuf[4]              # × T(ũ)
    for r in range(3):
        v[r] = buf[r] * scale
    for k in range(3):
        rate = (u[k] - ueff[k]) / tau[0 if u[k] >= ueff[k] else 1, k]
        if rate != 0.0:
            for r in range(3):
                v[r] += buf[3 + 3 * k + r] * rate


#: chunks of swimmers per kernel call (each allocates its scratch once)
_CHUNKS = 64


def _step_impl(state, u, dt, nsub, table):  # pragma: no cover
    """Advance the swimmers of :class:`SwimmerState` ``state`` by ``dt`` τ in ``nsub``
    sub-steps at target controls u (N, 3), looking up :class:`PhaseTable` ``table``; in
    chunks of swimmers, in parallel under ``parallel=True``.  Swimmers never share state, so
    the result depends neither on the thread count nor on the chunking."""
    h = dt / nsub
    decay = np.exp(-h / table.tau)
    decay_phase = np.exp(-h / table.tau_phase)
    # A parallel loop's body can use arrays and numbers from outside it, not tuples: take the
    # arrays out here, and gather the NamedTuples again inside the loop.
    pose, phase, ueff, uphase = state.pose, state.phase, state.effective, state.effective_phase
    vel, aux, shape = table.vel, table.aux, table.shape
    tau, tau_phase = table.tau, table.tau_phase
    total = pose.shape[0]
    chunks = min(total, _CHUNKS)
    for chunk in numba.prange(chunks):
        _step_chunk(SwimmerState(pose, phase, ueff, uphase), u,
                    SubSteps(h, nsub, decay, decay_phase),
                    PhaseTable(vel, aux, shape, tau, tau_phase),
                    chunk * total // chunks, (chunk + 1) * total // chunks)


@numba.njit(cache=True)
def _step_chunk(state, u, sub, table, first, last):  # pragma: no cover
    """Advance swimmers ``first`` … ``last`` − 1 of ``state`` by the :class:`SubSteps`
    ``sub`` at target controls u (N, 3).  The scratch is allocated once per chunk (one
    thread's under prange), not per swimmer."""
    scratch = _scratch(table)
    for n in range(first, last):
        _step_swimmer(n, state, u, sub, table, scratch)


@numba.njit(cache=True, inline="always")
def _step_swimmer(n, state, u, sub, table, scratch):  # pragma: no cover
    """Advance swimmer n of ``state`` by the :class:`SubSteps` ``sub`` at target control
    u[n] (3,): the effective controls relax exactly (exponential decay), the phase and the
    pose by the trapezoid rule."""
    vel, aux, shape, tau = table.vel, table.aux, table.shape, table.tau
    h, decay, decay_phase = sub.h, sub.decay, sub.decay_phase
    buf, abuf, before, after = scratch.buf, scratch.abuf, scratch.before, scratch.after
    ue, up = scratch.ue, scratch.up
    pose = state.pose
    ue[:] = state.effective[n]
    up[:] = state.effective_phase[n]
    un = u[n]
    ph = state.phase[n]
    x, y, th = pose[n, 0], pose[n, 1], pose[n, 2]
    _body(vel, aux, shape, tau, ph, ue, up, un, buf, abuf, before)
    f0 = _freq_at(aux, up, shape)
    for _ in range(sub.nsub):
        for k in range(3):
            # the distance to the target never changes sign: one row per hold
            ue[k] = un[k] + (ue[k] - un[k]) * decay[0 if un[k] >= ue[k] else 1, k]
            up[k] = un[k] + (up[k] - un[k]) * decay_phase[0 if un[k] >= up[k] else 1, k]
        f1 = _freq_at(aux, up, shape)
        ph += 0.5 * h * (f0 + f1)
        ph -= math.floor(ph)
        _body(vel, aux, shape, tau, ph, ue, up, un, buf, abuf, after)
        # the decoupled model's trapezoid rule on the pose (physics.rigid_body.pose_step)
        th1 = th + 0.5 * h * (before[2] + after[2])
        c0, s0, c1, s1 = math.cos(th), math.sin(th), math.cos(th1), math.sin(th1)
        x += 0.5 * h * ((c0 * before[0] - s0 * before[1]) + (c1 * after[0] - s1 * after[1]))
        y += 0.5 * h * ((s0 * before[0] + c0 * before[1]) + (s1 * after[0] + c1 * after[1]))
        th = th1
        f0 = f1
        for r in range(3):
            before[r] = after[r]
    pose[n, 0], pose[n, 1], pose[n, 2] = x, y, th
    state.phase[n] = ph
    state.effective[n] = ue
    state.effective_phase[n] = up


_step = numba.njit(cache=True)(_step_impl)
_step_parallel = numba.njit(cache=True, parallel=True)(_step_impl)


@numba.njit(cache=True)
def _velocity_all(state, u, table, out):  # pragma: no cover
    """Head-frame velocities out (N, 3) of the swimmers of ``state`` at target controls
    u (N, 3)."""
    scratch = _scratch(table)
    v = scratch.after
    for n in range(state.phase.shape[0]):
        _body(table.vel, table.aux, table.shape, table.tau, state.phase[n], state.effective[n],
              state.effective_phase[n], u[n], scratch.buf, scratch.abuf, v)
        out[n] = v


def _fields_impl(phase, ueff, idx, table, aux, shape, out):  # pragma: no cover
    """out (N, K, 3) = (γ, n⁺, n⁻) at nodes idx from table (na, nc, nv, M, m, 3), at the
    table phase ψ = φ + o(ũ).  One set of 32 cell × phase weights per swimmer serves all K
    nodes (each node's sum runs over the weights in the same order as :func:`_interp`)."""
    M = table.shape[3]
    for n in numba.prange(phase.shape[0]):
        abuf = np.empty(aux.shape[3])
        _grid_interp(aux, ueff[n], shape, abuf)
        psi = phase[n] + abuf[0]
        psi -= math.floor(psi)
        ia, ic, iv, j0, weights = _cell(ueff[n], psi, shape, M)
        out[n] = 0.0
        for c in range(32):
            w = weights[c]
            if w == 0.0:
                continue
            da, dc, dv = _CORNERS[c // 4]
            rows = table[ia + da, ic + dc, iv + dv, (j0 + c % 4) % M]
            for kk in range(idx.size):
                _accumulate(out[n, kk], w, rows[idx[kk]])


_fields = numba.njit(cache=True)(_fields_impl)
_fields_parallel = numba.njit(cache=True, parallel=True)(_fields_impl)
