"""What every DAE integrator of the package shares: the residual signature, the failure it
raises and the counters it keeps (:mod:`.ida` wraps SUNDIALS IDA, :mod:`.bdf` is compiled)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["ResidualFn", "SolverFailure", "SolverStats", "OutputState"]

#: ``residual(t, y, yp, r, p)``: writes F(t, y, y') (shape (n,)) into r; p is a float64
#: parameter vector.
ResidualFn = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]


class SolverFailure(RuntimeError):
    """The integrator could not continue; ``t`` is the last time reached, ``reason`` why."""

    def __init__(self, reason: str, t: float):
        super().__init__(f"solver failed at t = {t:.6g}: {reason}")
        self.reason = reason
        self.t = t


@dataclass
class SolverStats:
    """Counters of one solver (cumulative over all chunks and restarts)."""

    residual_calls: int = 0
    outputs: int = 0
    restarts: int = 0
    wall_time_s: float = 0.0
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"residual_calls": self.residual_calls, "outputs": self.outputs,
                "restarts": self.restarts, "wall_time_s": round(self.wall_time_s, 6),
                **self.extra}

    def add_counters(self, counters: dict[str, int]) -> None:
        """Accumulate an integrator's own counters (which a restart may reset) into ``extra``."""
        for key, value in counters.items():
            self.extra[key] = self.extra.get(key, 0) + value


class OutputState:
    """The state at the last output time, handed out as copies (base of both integrators,
    which keep it in ``_y`` and ``_yp``, shape (n,)), and advancing through many outputs."""

    _y: np.ndarray
    _yp: np.ndarray

    def advance(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def advance_many(self, times: np.ndarray, Y: np.ndarray) -> tuple[int, SolverFailure | None]:
        """Advance through the increasing ``times`` (k,), writing the state at each into the
        rows of ``Y`` (k, n); returns (rows written, the failure that stopped it or None)."""
        for k, t in enumerate(times):
            try:
                Y[k] = self.advance(float(t))[0]
            except SolverFailure as failure:
                return k, failure
        return len(times), None

    @property
    def y(self) -> np.ndarray:
        """State at the last output time (a copy), shape (n,)."""
        return self._y.copy()

    @property
    def yp(self) -> np.ndarray:
        """Time derivative at the last output time (a copy), shape (n,)."""
        return self._yp.copy()
