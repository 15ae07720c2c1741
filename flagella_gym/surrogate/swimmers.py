"""N surrogate swimmers stepped as arrays: latent state z (N, d), lab pose (N, 3), time (N,).

The interface is the phase model's (:class:`flagella_gym.phase.swimmer.PhaseSwimmers`), so one
vector env serves both: ``reset(mask, start, pose, controls)``, ``step(controls, dt, active)``,
``fields(index, rows)``, ``get_state``/``set_state``.  Controls are physical (μa, Sp, C) and
normalised to (a, c) by the surrogate's spans (ValueError outside them); Sp does not enter (the
decoupled beat does not depend on it).  A hold must be a whole number of the map's steps.
"""

from __future__ import annotations

import numpy as np

from ..physics.rigid_body import body_vector
from . import kernel
from .weights import SurrogateWeights

__all__ = ["SurrogateSwimmers"]

#: tolerance on a hold being a whole number of map steps (relative to the step)
_WHOLE = 1e-6


class SurrogateSwimmers:
    """N swimmers of one surrogate (module docstring).

    Args:
        weights: the trained surrogate.
        n: number of swimmers (≥ 1).
        parallel: step them on all numba threads (the same numbers).
    """

    def __init__(self, weights: SurrogateWeights, n: int, parallel: bool = False):
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n must be an integer in [1, inf), got {n!r}")
        self.weights, self.n, self.parallel = weights, int(n), bool(parallel)
        spec = weights.spec
        self.z = np.tile(weights.start[0], (self.n, 1))
        self.pose = np.zeros((self.n, 3))
        self.t = np.zeros(self.n)
        gamma_cols = np.arange(0, weights.mean.size, 3)
        w0, w1, w2 = (np.ascontiguousarray(w, np.float32) for w in weights.weights)
        b0, b1, b2 = (np.ascontiguousarray(b, np.float32) for b in weights.biases)
        self._net = kernel.Network(
            w0, b0, w1, b1, w2, b2, 1.0 / weights.z_scale, weights.step_scale.copy(),
            weights.mean[gamma_cols].copy(),
            np.ascontiguousarray(weights.basis[:, gamma_cols] * weights.scale[gamma_cols]),
            body_vector(spec.params), float(spec.step))
        # the state's decoding per field: mean (m,) and basis·scale (d, m), for the sensors
        self._field_mean = [weights.mean[k::3].copy() for k in range(3)]
        self._field_basis = [np.ascontiguousarray(weights.basis[:, k::3] * weights.scale[k::3])
                             for k in range(3)]
        self._decodings: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    # -- controls --------------------------------------------------------------------------
    def normalise(self, controls: np.ndarray) -> np.ndarray:
        """Physical controls (N, 3) = (μa, Sp, C) → normalised (N, 2) = (a, c); ValueError
        naming the control outside the surrogate's spans."""
        spec = self.weights.spec
        controls = np.asarray(controls, float)
        a = np.log(controls[:, 0] / spec.params.mu_a) / np.log(spec.activity_span)
        c = controls[:, 2] / spec.max_curvature
        for name, value, physical, limits in (
                ("mu_a", a, controls[:, 0],
                 (spec.params.mu_a / spec.activity_span, spec.params.mu_a * spec.activity_span)),
                ("curvature", c, controls[:, 2], (-spec.max_curvature, spec.max_curvature))):
            bad = ~(np.abs(value) <= 1.0 + 1e-9)
            if bad.any():
                raise ValueError(f"{name} must be in [{limits[0]:g}, {limits[1]:g}] on the "
                                 f"surrogate, got {physical[bad][0]!r}")
        return np.clip(np.stack([a, c], axis=1), -1.0, 1.0)

    def steps_for(self, dt: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        """Map steps (N,) int64 for holds dt (N,) τ of the ``active`` swimmers (0 for the
        others); ValueError unless each active hold is a whole number ≥ 0 of steps."""
        h = self.weights.spec.step
        dt = np.broadcast_to(np.asarray(dt, float), (self.n,))
        active = np.ones(self.n, bool) if active is None else np.asarray(active, bool)
        ratio = np.where(active, dt / h, 0.0)
        steps = np.rint(ratio)
        bad = ~((np.abs(ratio - steps) <= _WHOLE) & (steps >= 0))   # NaN is bad too
        if bad.any():
            raise ValueError(f"dt must be a whole multiple ≥ 0 of the surrogate's step {h:g} τ "
                             f"(control_interval on model='surrogate'), got {dt[bad][0]!r}")
        return steps.astype(np.int64)

    # -- state -----------------------------------------------------------------------------
    def reset(self, mask: np.ndarray, start: np.ndarray, pose: np.ndarray,
              controls: np.ndarray | None = None) -> None:
        """Swimmers ``mask`` (N,) onto the base cycle's cached snapshot ``start`` (N,) int (of
        16), lab pose (N, 3), time 0.  ``controls`` is accepted for the phase model's
        interface; a start is on the base control's cycle, where the snapshots are."""
        mask = np.asarray(mask, bool)
        k = np.asarray(start, np.int64)[mask]
        self.z[mask] = self.weights.start[k]
        self.pose[mask] = np.asarray(pose, float)[mask]
        self.t[mask] = 0.0

    def step(self, controls: np.ndarray, dt: float | np.ndarray,
             active: np.ndarray | None = None) -> None:
        """Hold physical ``controls`` (N, 3) for dt τ (scalar or (N,)); only ``active``."""
        self.step_normalised(self.normalise(controls), dt, active)

    def step_normalised(self, u: np.ndarray, dt: float | np.ndarray,
                        active: np.ndarray | None = None) -> None:
        """:meth:`step` with controls already normalised (u (N, 2) from :meth:`normalise`)."""
        steps = self.steps_for(dt, active)
        args = (self.z, self.pose, u, steps, self._net)
        if self.parallel:
            kernel.serial_first(kernel.advance_parallel, kernel.advance, args)
            kernel.advance_parallel(*args)
        else:
            kernel.advance(*args)
        self.t += np.where(steps > 0, np.broadcast_to(np.asarray(dt, float), (self.n,)), 0.0)

    def fields(self, sensor_index: np.ndarray,
               rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """γ (rad, head frame), n⁺, n⁻ at nodes ``sensor_index`` (K,), each (N, K) -- or
        (k, K) for swimmers ``rows`` (k,) only: the state decoded from z."""
        idx = np.asarray(sensor_index, np.int64)
        m = self._field_mean[0].size
        if idx.ndim != 1 or np.any(idx < 0) or np.any(idx >= m):
            raise ValueError(f"sensor_index must be node indices in [0, {m - 1}], got {idx!r}")
        rows = np.arange(self.n) if rows is None else np.asarray(rows, np.int64)
        mean, basis = self._decoding(idx)
        values = np.empty((rows.size, 3 * idx.size))
        kernel.decode(self.z, rows, mean, basis, values)
        k = idx.size
        return {"gamma": values[:, :k], "n_plus": values[:, k:2 * k],
                "n_minus": values[:, 2 * k:]}

    def _decoding(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mean (3K,) and basis·scale (d, 3K) of γ, n⁺, n⁻ at nodes ``idx``, side by
        side: sliced once per node set (an env reads the same sensors every step)."""
        key = idx.tobytes()
        if key not in self._decodings:
            self._decodings[key] = (
                np.concatenate([mean[idx] for mean in self._field_mean]),
                np.ascontiguousarray(np.concatenate([basis[:, idx] for basis in
                                                     self._field_basis], axis=1)))
        return self._decodings[key]

    def get_state(self) -> dict[str, np.ndarray]:
        """Copies of z, pose and t (for snapshots and pickling)."""
        return {"z": self.z.copy(), "pose": self.pose.copy(), "t": self.t.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Continue from :meth:`get_state`'s copies."""
        self.z[:], self.pose[:], self.t[:] = state["z"], state["pose"], state["t"]
