"""Linear response models of the beat (Sartori et al., eLife 2016), fitted to first modes.

The linearised elastohydrodynamic beat of a free axoneme (no static curvature), in the
dimensionless form of ``docs/linear-models.md``: the first mode ψ(s) of the tangent angle,
ψ(s, t) = ψ(s) e^{+iωt} + c.c., obeys

    ψ'''' − β ψ''' − χ ψ'' + i ω̄ ψ = 0,        f = χ (ψ − ψ(0) + Δb) + β ψ'

(s ∈ [0, 1] in units of L, f the motor force, χ = a²L²χ_dim/κ, β = aLβ_dim/κ, ω̄ = ξn ω L⁴/κ).
Free ends with a compliant base (Δb the basal sliding, χb its response):

    ψ'(0) = χb Δb,  ψ''(0) = f(0),  ψ'(1) = 0,  ψ''(1) = f(1),  ∫₀¹ f ds + χb Δb = 0.

χb is eliminated (first + last rows: ψ'(0) + ∫ f = 0), leaving four homogeneous equations in
the five unknowns (A₁..A₄, Δb) of ψ = Σ A_j e^{k_j s}; their null vector is the mode up to a
complex amplitude, and χb = ψ'(0)/Δb follows.  A mode needing an active base (Re χb < 0 or
Im χb < 0) is discarded.  Closures:

* ``sliding``:   χ = χ' + iχ'' (χ', χ'' ≤ 0, active), β = 0;
* ``curvature``: χ = χ' ≥ 0 (passive shear elasticity), β = iβ'' (dynamic curvature control).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import minimize

from ..analysis.modes import r_squared
from ..analysis.waveforms import ModeData

__all__ = ["LINEAR_MODELS", "OMEGA_BAR_RANGE", "K_MAX", "characteristic_roots",
           "boundary_matrix", "mode_shape", "LinearMode", "linear_mode", "amplitude_r_squared",
           "LinearFit", "fit_linear", "omega_bar_from"]

LINEAR_MODELS = ("sliding", "curvature")
# ω̄ = Sp⁴ searched when the data do not fix it: Sp from 1 to 10 (Chlamydomonas ≈ 10–70).
OMEGA_BAR_RANGE = (1.0, 1.0e4)
# Search box of the two response parameters (dimensionless); the article's wild-type fits lie
# well inside (sliding χ ≈ −12.5 − 1.1i, curvature χ ≈ 20, β ≈ −8.6i).
_BOX = {"sliding": ((-400.0, 0.0), (-400.0, 0.0)),
        "curvature": ((0.0, 400.0), (-60.0, 60.0))}


def omega_bar_from(omega_rad_s: float, length_um: float, kappa_pn_um2: float = 580.0,
                   xi_n: float = 0.0049) -> float:
    """ω̄ = ξn ω L⁴ / κ from the beat's ω (rad/s), the length (µm), κ (pN µm²) and ξn
    (pN s µm⁻²); defaults are the article's Chlamydomonas constants."""
    return xi_n * omega_rad_s * length_um ** 4 / kappa_pn_um2


def characteristic_roots(chi: complex, beta: complex, omega_bar: complex) -> np.ndarray:
    """The four roots k of k⁴ − β k³ − χ k² + i ω̄ = 0, shape (4,) complex."""
    return np.roots([1.0, -beta, -chi, 0.0, 1j * omega_bar])


# Modes may not vary faster than |k| = K_MAX (about five wavelengths per length; measured beats
# have one or two, and the article's fits |k| ≈ 10) nor faster than the data's grid resolves,
# |k| Δs ≤ π/2 (four points per wavelength or e-fold): otherwise a short wave bends the fit
# through the noise.
K_MAX = 30.0
_RESOLUTION = math.pi / 2


def _basis(k: np.ndarray) -> np.ndarray:
    """Anchor s_j of each exponential e^{k_j (s − s_j)}: 1 for growing ones, so that no
    entry exceeds 1 in modulus (e^{k} reaches 1e8 at large |χ|)."""
    return (k.real > 0).astype(float)


def boundary_matrix(chi: complex, beta: complex, omega_bar: complex
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Roots k (4,) and the 4 × 5 matrix of ψ''(0) = f(0), ψ'(1) = 0, ψ''(1) = f(1) and
    ψ'(0) + ∫f = 0 acting on (A₁..A₄, Δb), with ψ = Σ A_j e^{k_j (s − s_j)}."""
    k = characteristic_roots(chi, beta, omega_bar)
    anchor = _basis(k)
    at0, at1 = np.exp(-k * anchor), np.exp(k * (1.0 - anchor))
    m = np.empty((4, 5), complex)
    m[0, :4] = (k * k - beta * k) * at0
    m[1, :4] = k * at1
    m[2, :4] = (k * k - beta * k - chi) * at1 + chi * at0
    m[3, :4] = k * at0 + chi * ((at1 - at0) / k - at0) + beta * (at1 - at0)
    m[:, 4] = [-chi, 0.0, -chi, chi]
    return k, m


def mode_shape(k: np.ndarray, a: np.ndarray, s: np.ndarray, order: int = 0) -> np.ndarray:
    """The ``order``-th s-derivative of ψ = Σ a_j e^{k_j (s − s_j)} (anchors of
    :func:`boundary_matrix`) on ``s`` (m,), complex (m,)."""
    s = np.atleast_1d(np.asarray(s, float))
    return np.exp(np.outer(s, k) - k * _basis(k)) @ (a * k ** order)


@dataclass(frozen=True)
class LinearMode:
    """A linear mode on ``s`` (m,): ``psi`` the tangent angle's mode (lab frame), ``relative``
    = ψ − ψ(0) (as measured relative to the base), χb the base's response (NaN if Δb = 0);
    ``roots`` k, ``coefficients`` a and ``delta_b`` the null vector (see :func:`mode_shape`)."""

    s: np.ndarray
    psi: np.ndarray
    relative: np.ndarray
    chi_b: complex
    roots: np.ndarray
    coefficients: np.ndarray
    delta_b: complex


def linear_mode(chi: complex, beta: complex, omega_bar: float, s: np.ndarray) -> LinearMode:
    """The mode of the free–free beat with compliant base for (χ, β, ω̄) on ``s`` (m,)."""
    k, m = boundary_matrix(chi, beta, omega_bar)
    null = np.linalg.svd(m)[2][-1].conj()          # right singular vector of σ = 0
    a, delta_b = null[:4], complex(null[4])
    psi = mode_shape(k, a, s)
    psi0, dpsi0 = mode_shape(k, a, 0.0)[0], mode_shape(k, a, 0.0, 1)[0]
    chi_b = dpsi0 / delta_b if abs(delta_b) > 1e-14 * np.abs(null).max() else complex("nan")
    return LinearMode(np.asarray(s, float), psi, psi - psi0, complex(chi_b), k, a, delta_b)


def amplitude_r_squared(reference: np.ndarray, shape: np.ndarray) -> tuple[float, complex]:
    """R² of ``reference`` against c·``shape`` with the best complex amplitude c (closed form
    c = shapeᴴ ref / shapeᴴ shape), and c."""
    norm = float(np.vdot(shape, shape).real)
    if norm == 0.0 or not math.isfinite(norm):
        return -math.inf, 0j
    c = np.vdot(shape, reference) / norm
    return r_squared(reference, c * shape), complex(c)


def _responses(model: str, p1: float, p2: float) -> tuple[complex, complex]:
    """(χ, β) of a closure from its two real parameters."""
    if model == "sliding":
        return complex(p1, p2), 0j
    return complex(p1, 0.0), complex(0.0, p2)


@dataclass
class LinearFit:
    """Best linear fit: R², response parameters (dimensionless), χb, ω̄ and whether ω̄ was
    fitted (the data did not fix it); ``mode`` = c·(ψ − ψ(0)) on ``s``."""

    model: str
    r2: float
    chi: complex
    beta: complex
    chi_b: complex
    omega_bar: float
    omega_bar_fitted: bool
    mode: np.ndarray
    s: np.ndarray
    evaluations: int

    def summary(self) -> dict:
        """JSON-ready fields (complex numbers as real/imaginary pairs)."""
        return {"model": f"linear-{self.model}", "r2": self.r2,
                "chi_real": self.chi.real, "chi_imag": self.chi.imag,
                "beta_real": self.beta.real, "beta_imag": self.beta.imag,
                "chi_b_real": self.chi_b.real, "chi_b_imag": self.chi_b.imag,
                "omega_bar": self.omega_bar,
                "omega_bar_source": "fitted" if self.omega_bar_fitted else "data"}


def _score(model: str, target: np.ndarray, s: np.ndarray, p1: float, p2: float,
           omega_bar: float) -> tuple[float, float]:
    """R² of the closure's mode at (p1, p2, ω̄) and how active its base is:
    (max(0, −Re χb) + max(0, −Im χb)) / |χb|, 0 for a passive base; (−inf, inf) outside the box
    or for a short-wave mode (a root with |k| > K_MAX or |k| Δs > π/2)."""
    (lo1, hi1), (lo2, hi2) = _BOX[model]
    if not (lo1 <= p1 <= hi1 and lo2 <= p2 <= hi2):
        return -math.inf, math.inf
    chi, beta = _responses(model, p1, p2)
    mode = linear_mode(chi, beta, omega_bar, s)
    k_max = np.abs(mode.roots).max()
    if k_max > K_MAX or k_max * np.diff(s).max() > _RESOLUTION:
        return -math.inf, math.inf   # short waves: they would fit the noise, not the beat
    cb = mode.chi_b
    if not (math.isfinite(cb.real) and math.isfinite(cb.imag)):
        return -math.inf, math.inf
    active = (max(0.0, -cb.real) + max(0.0, -cb.imag)) / max(abs(cb), 1e-300)
    return amplitude_r_squared(target, mode.relative)[0], active


def _loss(score: float) -> float:
    """1 − score, and a wall (10) outside the box."""
    return 1.0 - score if math.isfinite(score) else 10.0


def _nelder_mead(value: Callable[[np.ndarray], float], x0: np.ndarray, upper: list[float],
                 shrink: float = 1.0) -> None:
    """Maximise ``value`` by Nelder–Mead from ``x0`` (``value`` records the best passive mode
    itself); the first simplex steps by 15 % of each coordinate (at least 1; 0.2 in log ω̄)
    times ``shrink``, into the box (``upper`` its upper bounds)."""
    steps = []
    for j, xj in enumerate(x0):
        step = shrink * (0.2 if j == 2 else max(1.0, 0.15 * abs(xj)))
        steps.append(-step if xj + step > upper[j] else step)
    simplex = np.vstack([x0] + [x0 + np.eye(len(x0))[j] * steps[j] for j in range(len(x0))])
    minimize(lambda x: _loss(value(x)), x0, method="Nelder-Mead",
             options={"initial_simplex": simplex, "maxfev": 300 * len(x0),
                      "xatol": 1e-6, "fatol": 1e-12})


def _distinct_best(scores: np.ndarray, index: np.ndarray, count: int) -> list[int]:
    """Up to ``count`` seeds by decreasing score, each at least two grid steps (in the two
    response parameters) from those taken: near-degenerate ridges of good fits would
    otherwise take every start."""
    taken: list[int] = []
    for i in np.argsort(-scores):
        if not math.isfinite(scores[i]) or len(taken) == count:
            break
        if all(np.abs(index[i] - index[j]).max() >= 2 for j in taken):
            taken.append(int(i))
    return taken


def fit_linear(data: ModeData, model: str, omega_bar: float | None = None, starts: int = 12,
               seeds_per_axis: int = 17) -> LinearFit:
    """Fit closure ``model`` ("sliding" or "curvature") to ``data``'s first mode (relative to
    its base): a seed grid over the two response parameters (and log ω̄ over
    :data:`OMEGA_BAR_RANGE` when ``omega_bar`` is None and the data carry none), then
    Nelder–Mead from the ``starts`` best distinct seeds and two restarts; the best R² seen
    among modes with a passive base is returned."""
    if model not in LINEAR_MODELS:
        raise ValueError(f"model must be one of {LINEAR_MODELS}, got {model!r}")
    if omega_bar is None and math.isfinite(getattr(data, "omega_bar", math.nan)):
        omega_bar = float(data.omega_bar)
    if omega_bar is not None and not (math.isfinite(omega_bar) and omega_bar > 0):
        raise ValueError(f"omega_bar must be a finite number in (0, inf), got {omega_bar!r}")
    s = np.asarray(data.s, float)
    target = np.asarray(data.mode, complex)   # relative to the base, as measured
    free_omega = omega_bar is None
    log_lo, log_hi = (math.log(v) for v in OMEGA_BAR_RANGE)
    count = 0
    passive = {"r2": -math.inf, "x": None}   # best mode with a passive base seen so far

    def value(x: np.ndarray) -> float:
        """R² minus the base's activity: passive islands can be small, so the search is
        guided across active regions by the penalty, and only passive modes are kept."""
        nonlocal count
        count += 1
        if free_omega and not log_lo <= x[2] <= log_hi:
            return -math.inf
        w = math.exp(x[2]) if free_omega else omega_bar
        r2, active = _score(model, target, s, float(x[0]), float(x[1]), w)
        if active == 0.0 and r2 > passive["r2"]:
            passive.update(r2=r2, x=np.array(x, float))
        return r2 - active

    (lo1, hi1), (lo2, hi2) = _BOX[model]
    # Seeds denser near zero (quadratic spacing): the article's fits have |χ| ~ 10–20.
    u = np.linspace(0.0, 1.0, seeds_per_axis) ** 2
    axis1 = lo1 + (hi1 - lo1) * (u if lo1 == 0.0 else 1.0 - u)
    axis2 = (lo2 + (hi2 - lo2) * (1.0 - u)) if hi2 == 0.0 else \
        np.concatenate([-u[:0:-1], u]) * hi2
    axes = [axis1, axis2] + ([np.linspace(log_lo, log_hi, 9)] if free_omega else [])
    seeds = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T
    index = np.array(np.meshgrid(*(np.arange(a.size) for a in axes), indexing="ij")
                     ).reshape(len(axes), -1).T
    scores = np.array([value(x) for x in seeds])
    upper = [hi1, hi2] + ([log_hi] if free_omega else [])
    for i in _distinct_best(scores, index[:, :2], starts):
        _nelder_mead(value, seeds[i], upper)
    if passive["x"] is None:
        raise ValueError(f"no {model}-control mode with a passive base fits this data "
                         f"(search box {_BOX[model]})")
    for shrink in (0.3, 0.1):  # restarts from the best: Nelder–Mead stalls on a wall
        _nelder_mead(value, passive["x"], upper, shrink)
    best_x = passive["x"]
    w = math.exp(best_x[2]) if free_omega else omega_bar
    chi, beta = _responses(model, float(best_x[0]), float(best_x[1]))
    mode = linear_mode(chi, beta, w, s)
    r2, c = amplitude_r_squared(target, mode.relative)
    return LinearFit(model, float(r2), chi, beta, mode.chi_b, float(w), free_omega,
                     c * mode.relative, s, count)
