"""What the package's DAE models share: tolerances per kind of unknown and the parameters at
which the Jacobian's sparsity is probed."""

from __future__ import annotations

import numpy as np

from ..numerics.consistency import consistent_state
from ..parameters import MotorParams

__all__ = ["BandedDAE", "GENERIC"]

#: Every coupling on (motors, internal viscosity, curvature, sliding feedback), terms of order
#: one: at a strongly driven state a motor rate e^{f*(1 ± ζV)} underflows, and the unknowns it
#: couples become invisible to a sparsity probe.
GENERIC = dict(mu=1.0, mu_a=1.0, eta=0.5, zeta=0.5, f_star=1.0, lam=1.0, curvature=0.1,
               feedback=True)


class BandedDAE:
    """Base of the package's models (see :class:`~.protocol.Model`).

    A subclass names the physics module that holds its DAE, ``class M(BandedDAE,
    physics=module)``, which gives it the module's ``residual``, ``LOWER_BANDWIDTH`` /
    ``UPPER_BANDWIDTH``, ``pack_params``, ``algebraic_mask`` and ``motor_mask``; this base adds
    :meth:`atol`, :meth:`structure_params` and :meth:`consistent` (Newton on the compiled
    residual).
    """

    params_type: type = MotorParams

    def __init_subclass__(cls, physics=None, **kwargs):
        super().__init_subclass__(**kwargs)
        if physics is not None:
            cls.residual = staticmethod(physics.residual)
            cls.lband, cls.uband = physics.LOWER_BANDWIDTH, physics.UPPER_BANDWIDTH
            for name in ("pack_params", "algebraic_mask", "motor_mask", "unpack"):
                setattr(cls, name, staticmethod(getattr(physics, name)))

    def structure_params(self, points: int) -> np.ndarray:
        """The residual's parameter vector at :data:`GENERIC` (the sparsity probe's)."""
        generic = self.params_type(**GENERIC)
        return self.pack_params(generic, points)

    def atol(self, points: int, shape: float, motors: float, algebraic: float) -> np.ndarray:
        """Absolute tolerances per unknown (n,): ``shape`` on angles, ``motors`` on bound
        fractions, ``algebraic`` on the algebraic unknowns."""
        atol = np.full(self.shape_mask(points).shape[0], shape)
        atol[self.motor_mask(points)] = motors
        atol[self.algebraic_mask(points)] = algebraic
        return atol

    def consistent(self, t: float, y: np.ndarray, yp: np.ndarray, params: MotorParams,
                   points: int) -> tuple[np.ndarray, np.ndarray]:
        """Consistent copies (y, y') keeping y's differential unknowns (the bound fractions
        clipped at 0: they may sit a tolerance below it, and IDA's n ≥ 0 constraint rejects
        such a restart state -- a change far below the solver's own error)."""
        y = y.copy()
        motors = self.motor_mask(points)
        y[motors] = np.maximum(y[motors], 0.0)
        return consistent_state(self.residual, self.pack_params(params, points), t, y, yp,
                                self.algebraic_mask(points), self.lband, self.uband)

    def __repr__(self) -> str:
        return f"<model {self.name!r}>"
