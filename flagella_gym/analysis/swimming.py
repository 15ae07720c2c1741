"""Swimming measures of a free-swimmer result (chemoEH or decoupled Dataset).

* head velocity v^h: head-centre displacement over a whole number of beats, per τ, along the
  mean swimming direction (L/τ); ``head_first`` says whether that is towards the head;
* distance per beat, heading drift (rad/τ) and path curvature (drift / v^h, 1/L, signed:
  positive turns counter-clockwise);
* decoupling ratio Ĥ = std(N) / std(μγ) over the window and arclength;
* wavenumber q by the autocorrelation of the shape along s (docs/model.md).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .modes import fundamental_mode
from .summary import limit_cycle

__all__ = ["head_centre", "swimming_measures", "wavenumber", "decoupling_ratio",
           "force_balance"]


def head_centre(ds: xr.Dataset) -> np.ndarray:
    """Head centre r0 − ε t0 per time, shape (n_t, 2)."""
    eps = float(ds.attrs["head_major"])
    theta0 = ds["theta0"].values
    return np.stack([ds["x0"].values - eps * np.cos(theta0),
                     ds["y0"].values - eps * np.sin(theta0)], axis=1)


def wavenumber(angle: np.ndarray, s: np.ndarray) -> float:
    """q from the autocorrelation along s of a tangent angle ``angle`` (n_t, m) (docs/model.md).

    A_k = ⟨Σ_i θ(s_{i+k}) θ(s_i)⟩_t; the interior extremum of largest magnitude gives the
    wavelength (a peak at k: λ = k h; a valley: λ = 2 k h, less than one wave fits).  Use the
    lab-frame θ of a swimmer: that is the paper's (and docs/model.md's check value's) convention.
    """
    m = angle.shape[1]
    h = float(s[1] - s[0])
    acf = np.array([np.mean(np.sum(angle[:, k:] * angle[:, :m - k], axis=1))
                    for k in range(m - 1)])
    d = np.diff(acf)
    extrema = [k for k in range(1, m - 2) if d[k - 1] * d[k] < 0]
    if not extrema:
        return math.nan
    k = max(extrema, key=lambda j: abs(acf[j]))
    wavelength = k * h if acf[k] > 0 else 2.0 * k * h
    return 2.0 * math.pi / wavelength


def decoupling_ratio(ds: xr.Dataset, discard: float = 0.5) -> float:
    """Ĥ = std(N) / std(μγ) over the limit-cycle window (NaN without N)."""
    if "N" not in ds:
        return math.nan
    n = limit_cycle(ds, "N", discard).values
    g = limit_cycle(ds, "gamma", discard).values
    return float(np.std(n) / np.std(float(ds.attrs["mu"]) * g))


def swimming_measures(ds: xr.Dataset, discard: float = 0.5) -> dict:
    """Measures of the limit-cycle part of a swimmer run (after the first ``discard``)."""
    gamma = limit_cycle(ds, "gamma", discard)
    t = gamma["time"].values
    fm = fundamental_mode(gamma.values, t)
    beats = max(1, int((t[-1] - t[0]) / fm.period))
    sel = t >= t[-1] - beats * fm.period
    t_win = t[sel]
    part = ds.sel(time=slice(t_win[0], None))
    head = head_centre(part)
    duration = float(t_win[-1] - t_win[0])
    disp = head[-1] - head[0]
    speed = float(np.hypot(*disp)) / duration
    theta0 = part["theta0"].values
    heading = np.array([np.cos(theta0).mean(), np.sin(theta0).mean()])
    head_first = bool(np.dot(disp, -heading) > 0)
    drift = float(theta0[-1] - theta0[0]) / duration
    return {
        "beat_frequency": fm.frequency, "period": fm.period,
        "head_velocity": speed, "head_first": head_first,
        "distance_per_beat": speed * fm.period,
        "heading_drift": drift,
        "path_curvature": drift / speed if speed > 0 else math.nan,
        "wavenumber": wavenumber(limit_cycle(ds, "theta", discard).values, gamma["s"].values),
        "decoupling_ratio": decoupling_ratio(ds, discard),
        "beats_analysed": beats,
    }


def force_balance(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Total external force and torque on head + flagellum per time, relative to their scale.

    An independent check of a swimmer result: velocities are finite differences in time of the
    saved lab-frame centreline, drag is RFT (ξt = ξn/2) plus the head's; a free swimmer has
    zero total force and torque.  Returns (|F| / ∫|f| ds, |M| / ∫|r − r0||f| ds), each (n_t,).
    """
    from ..parameters import SwimmerParams
    from ..physics.hydro import head_drag

    names = [f for f in SwimmerParams.__dataclass_fields__]
    params = SwimmerParams(**{k: (bool(ds.attrs[k]) if k == "feedback" else float(ds.attrs[k]))
                              for k in names})
    t = ds["time"].values
    s = ds["s"].values
    pos = np.stack([ds["x"].values, ds["y"].values], axis=-1)            # (n_t, m, 2)
    vel = np.gradient(pos, t, axis=0)
    theta = ds["theta"].values
    tan = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    nor = np.stack([-tan[..., 1], tan[..., 0]], axis=-1)
    sp4 = params.sp**4
    un = np.sum(vel * nor, axis=-1, keepdims=True)
    ut = np.sum(vel * tan, axis=-1, keepdims=True)
    f = -sp4 * (un * nor + 0.5 * ut * tan)
    head = head_centre(ds)
    head_vel = np.gradient(head, t, axis=0)
    w = np.gradient(ds["theta0"].values, t)
    drag = head_drag(params)
    t0, n0 = tan[:, 0], nor[:, 0]
    f_head = -(drag.tangential * np.sum(head_vel * t0, -1, keepdims=True) * t0
               + drag.normal * np.sum(head_vel * n0, -1, keepdims=True) * n0)
    force = np.trapezoid(f, s, axis=1) + f_head
    rel = pos - pos[:, :1]
    hrel = head - pos[:, 0]
    torque = (np.trapezoid(rel[..., 0] * f[..., 1] - rel[..., 1] * f[..., 0], s, axis=1)
              + hrel[:, 0] * f_head[:, 1] - hrel[:, 1] * f_head[:, 0] - drag.rotational * w)
    f_scale = np.trapezoid(np.linalg.norm(f, axis=-1), s, axis=1)
    m_scale = np.trapezoid(np.linalg.norm(rel, axis=-1) * np.linalg.norm(f, axis=-1), s, axis=1)
    return np.linalg.norm(force, axis=-1) / f_scale, np.abs(torque) / m_scale
