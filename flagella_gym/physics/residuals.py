"""The package's DAE residuals behind one compiled entry point, selected by a model number.

The compiled BDF kernel calls ``model_residual(model, t, y, yp, r, p)`` instead of taking the
residual as an argument: numba cannot cache a function that receives another compiled function
(every new process would recompile the integrator), but it can cache this dispatch.
"""

from __future__ import annotations

import numba
import numpy as np

from . import chemoeh_dae, rd_dae

__all__ = ["RD", "CHEMOEH", "model_residual", "model_has_jacobian", "model_jacobian",
           "model_detached_start",
           "model_relaxation", "model_number"]

RD, CHEMOEH = 0, 1
_NUMBERS = {rd_dae.residual: RD, chemoeh_dae.residual: CHEMOEH}


@numba.njit(cache=True)
def model_residual(model: int, t: float, y: np.ndarray, yp: np.ndarray, r: np.ndarray,
                   p: np.ndarray) -> None:
    """F(t, y, y') of model ``model`` (RD or CHEMOEH) written into r."""
    if model == RD:
        rd_dae.residual(t, y, yp, r, p)
    else:
        chemoeh_dae.residual(t, y, yp, r, p)


@numba.njit(cache=True)
def model_has_jacobian(model: int) -> bool:
    """Whether model ``model`` writes out its exact Jacobian (:func:`model_jacobian`): RD and
    chemoEH do; the kernel's difference quotients are for a model that does not."""
    return model == RD or model == CHEMOEH


@numba.njit(cache=True)
def model_detached_start(model: int) -> bool:
    """Whether the BDF kernel may retry a failed try of model ``model`` from a detached start
    (:func:`~flagella_gym.numerics.bdf_kernel._detached_guess`, part of stiff decay) however
    often such retries have failed; a model for which this is False stops after
    ``bdf_kernel.DETACHED_FAILS_MAX`` of them failed the error test since the last step that
    passed at its first try (or the last restart).

    RD: True.  chemoEH: False.  With its exact Jacobian, Newton from the predictor reaches a
    slowly detaching tip team's quasi-steady branch by itself, and the detached start there
    made the team chatter between that branch and 0 (one Newton and one error-test failure
    per step at h ≈ 4e-8 τ: 66 000 steps in 0.3 τ of the bull-sperm run at rtol 1e-9, then a
    failure); but the runaways after a switch or at low activity still need it
    (docs/model.md §7.3, §7.5)."""
    return model == RD


@numba.njit(cache=True)
def model_jacobian(model: int, t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray,
                   uband: int, fy: np.ndarray, fyp: np.ndarray) -> bool:
    """The exact band Jacobians ∂F/∂y, ∂F/∂y' of model ``model`` into fy, fyp (the BDF
    kernel's storage), if it has them written out (RD, chemoEH: True); False if not, and the
    kernel takes difference quotients."""
    if model == RD:
        rd_dae.jacobian(t, y, yp, p, uband, fy, fyp)
    elif model == CHEMOEH:
        chemoeh_dae.jacobian(t, y, yp, p, uband, fy, fyp)
    return model_has_jacobian(model)


@numba.njit(cache=True)
def model_relaxation(model: int, y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Each unknown's own relaxation rate |∂F_i/∂y_i| / |∂F_i/∂y_i'| at the state y (per τ;
    0 where the model does not report one) of model ``model``, written into out: the
    stiffness the BDF kernel's error test compares with 1/h."""
    if model == RD:
        rd_dae.relaxation_rates(y, p, out)
    else:
        chemoeh_dae.relaxation_rates(y, p, out)


def model_number(residual) -> int:
    """The number of a package residual (ValueError for any other function)."""
    try:
        return _NUMBERS[residual]
    except (KeyError, TypeError):
        raise ValueError("the compiled BDF integrator runs the package's residuals "
                         "(rd_dae.residual, chemoeh_dae.residual); use integrator='ida' for "
                         "others") from None
