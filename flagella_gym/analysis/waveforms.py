"""Load measured beats: tangent-angle waveforms ψ(s, t) or first-Fourier-mode files.

Accepted layouts (arclength normalised to s ∈ [0, 1], base at s = 0; angles in rad):

* NPZ waveform: ``psi`` (n_t, m) and ``dt`` (s) or ``time`` (n_t,); optional ``s`` (m,).
* CSV waveform: one row per frame, the first column time (s), the others ψ at equally spaced s;
  an optional header row.
* MAT (MATLAB v5) centrelines: ``X``, ``Y`` and optionally ``Z`` (n_points, n_t) -- plain
  arrays or cell arrays with one cell per cell/sperm (pick with ``cell``, 0-based) -- sampled at
  ``fps`` frames per second.  3D data are projected onto their beat plane (the two leading
  principal axes of all points), then ψ = atan2(dv/ds, du/ds) on a uniform arclength grid.
* NPZ first mode: ``mode`` (complex), or ``mode_real`` and ``mode_imag``, or ``amplitude`` and
  ``phase``; optional ``s``, ``omega`` (rad/s) and ``omega_bar`` (ξn ω L⁴/κ, for the linear
  response models of :mod:`flagella_gym.fitting.linear_response`).
* CSV first mode: header ``s,amplitude,phase``.

Fits compare modes of the angle relative to the base, ψ(s, t) − ψ(0, t) (the paper's γ_exp):
:func:`load_mode` takes a waveform's relative angle, and a first-mode file is taken as
relative already.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass

import numpy as np

from .modes import fundamental_mode

__all__ = ["Waveform", "ModeData", "load_waveform", "load_mode", "centreline_angles",
           "beat_plane_projection", "DATA_EXTENSIONS", "data_files"]

DATA_EXTENSIONS = (".npz", ".csv", ".mat")


@dataclass(frozen=True)
class Waveform:
    """ψ (n_t, m) on ``s`` (m,) at frame interval ``dt`` (s)."""

    psi: np.ndarray
    s: np.ndarray
    dt: float


@dataclass(frozen=True)
class ModeData:
    """A first Fourier mode (complex, (m,)) on ``s``; ``omega`` in rad/s (NaN if unknown);
    ``omega_bar`` = ξn ω L⁴/κ if the file states it (NaN otherwise)."""

    mode: np.ndarray
    s: np.ndarray
    omega: float
    omega_bar: float = float("nan")

    def on(self, s: np.ndarray) -> np.ndarray:
        """The mode interpolated (real and imaginary parts) onto the grid ``s``."""
        return np.interp(s, self.s, self.mode.real) + 1j * np.interp(s, self.s, self.mode.imag)


def beat_plane_projection(points: np.ndarray) -> np.ndarray:
    """(n_t, n_points, 3) → (n_t, n_points, 2) coordinates in the plane of the two leading
    principal axes of all points (the first is oriented base → tip)."""
    flat = points.reshape(-1, 3)
    centred = flat - flat.mean(axis=0)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)
    e1, e2 = axes[0], axes[1]
    if np.mean(points[:, -1] - points[:, 0], axis=0) @ e1 < 0:
        e1 = -e1
    return np.stack([points @ e1, points @ e2], axis=-1)


def centreline_angles(xy: np.ndarray, m: int = 101) -> np.ndarray:
    """Tangent angle ψ (n_t, m) on a uniform normalised arclength grid from planar
    centrelines ``xy`` (n_t, n_points, 2); ψ unwrapped along s."""
    seg = np.diff(xy, axis=1)
    angle = np.unwrap(np.arctan2(seg[..., 1], seg[..., 0]), axis=1)
    length = np.linalg.norm(seg, axis=-1)
    s_mid = (np.cumsum(length, axis=1) - 0.5 * length) / length.sum(axis=1, keepdims=True)
    grid = np.linspace(0.0, 1.0, m)
    return np.stack([np.interp(grid, s_mid[k], angle[k]) for k in range(xy.shape[0])])


def _from_mat(path: str, cell: int, fps: float, m: int) -> Waveform:
    from scipy.io import loadmat
    data = loadmat(path)
    coords = []
    for name in ("X", "Y", "Z"):
        if name not in data:
            continue
        value = data[name]
        if value.dtype == object:
            if not 0 <= cell < value.size:
                raise ValueError(f"cell must be in [0, {value.size - 1}], got {cell}")
            value = value.ravel()[cell]
        coords.append(np.asarray(value, float))
    if len(coords) < 2 or coords[0].size == 0:
        raise ValueError(f"{path}: needs X and Y (n_points, n_t) for cell {cell}")
    points = np.stack(coords, axis=-1).transpose(1, 0, 2)        # (n_t, n_points, 2|3)
    xy = beat_plane_projection(points) if points.shape[-1] == 3 else points
    return Waveform(centreline_angles(xy, m), np.linspace(0.0, 1.0, m), 1.0 / fps)


def load_waveform(path: str, cell: int = 0, fps: float = 90.0, m: int = 101) -> Waveform:
    """A tangent-angle waveform from NPZ, CSV or MAT (see the module docstring)."""
    ext = os.path.splitext(path)[1].lower()
    if not os.path.exists(path):
        raise ValueError(f"DATA: no such file {path!r}")
    if ext == ".mat":
        return _from_mat(path, cell, fps, m)
    if ext == ".npz":
        with np.load(path) as data:
            psi = np.asarray(data["psi"], float)
            dt = float(data["dt"]) if "dt" in data else float(np.mean(np.diff(data["time"])))
            s = np.asarray(data["s"], float) if "s" in data else np.linspace(0, 1, psi.shape[1])
        return Waveform(psi, s, dt)
    if ext == ".csv":
        table = np.genfromtxt(path, delimiter=",", skip_header=_header_rows(path))
        return Waveform(table[:, 1:], np.linspace(0.0, 1.0, table.shape[1] - 1),
                        float(np.mean(np.diff(table[:, 0]))))
    raise ValueError(f"DATA must be .npz, .csv or .mat, got {path!r}")


def _header_rows(path: str) -> int:
    with open(path) as f:
        first = f.readline().split(",")[0].strip()
    try:
        float(first)
        return 0
    except ValueError:
        return 1


def _mode_from_npz(path: str, data) -> ModeData:
    """A first-mode NPZ (``data`` an open NpzFile) in any of the layouts of the docstring."""
    keys = set(data.files)
    if "mode" in keys:
        mode = np.asarray(data["mode"])
    elif {"mode_real", "mode_imag"} <= keys:
        mode = data["mode_real"] + 1j * data["mode_imag"]
    elif {"amplitude", "phase"} <= keys:
        mode = data["amplitude"] * np.exp(1j * data["phase"])
    else:
        raise ValueError(f"{path}: an NPZ needs psi (waveform) or a first mode: mode (complex), "
                         f"mode_real + mode_imag, or amplitude + phase; found {sorted(keys)}")
    mode = np.asarray(mode, complex).ravel()
    s = np.asarray(data["s"], float).ravel() if "s" in keys else np.linspace(0.0, 1.0, mode.size)
    if s.shape != mode.shape or mode.size < 2:
        raise ValueError(f"{path}: mode and s must be 1D of equal length >= 2, got "
                         f"{mode.shape} and {s.shape}")
    omega = float(data["omega"]) if "omega" in keys else float("nan")
    omega_bar = float(data["omega_bar"]) if "omega_bar" in keys else float("nan")
    return ModeData(mode, s, omega, omega_bar)


def data_files(paths: list[str]) -> list[str]:
    """``paths`` with every folder replaced by its data files (sorted, by extension in
    :data:`DATA_EXTENSIONS`); a missing path or an empty folder is an error naming it."""
    out: list[str] = []
    for path in paths:
        if os.path.isdir(path):
            found = sorted(os.path.join(path, f) for f in os.listdir(path)
                           if os.path.splitext(f)[1].lower() in DATA_EXTENSIONS)
            if not found:
                raise ValueError(f"DATA: folder {path!r} holds no {'/'.join(DATA_EXTENSIONS)} "
                                 "file")
            out.extend(found)
        elif os.path.isfile(path):
            out.append(path)
        else:
            raise ValueError(f"DATA: no such file or folder {path!r}")
    return out


def load_mode(path: str, cell: int = 0, fps: float = 90.0, m: int = 101) -> ModeData:
    """The first Fourier mode of a data file: computed from a waveform's angle relative to its
    base, ψ(s, t) − ψ(0, t) (the paper's γ_exp), or read from a first-mode file (taken as
    relative to the base already: NPZ with ``mode``, ``mode_real``/``amplitude``, CSV with
    ``s,amplitude,phase``).  A file that cannot be read as any of these raises ValueError
    naming it and what is wrong."""
    if not os.path.isfile(path):
        raise ValueError(f"DATA: no such file {path!r}")
    try:
        return _load_mode(path, cell, fps, m)
    except ValueError as exc:
        if path in str(exc):
            raise
        if "allow_pickle" in str(exc):   # numpy's advice to unpickle: never for data files
            raise ValueError(f"DATA {path!r}: not an NPZ of arrays (it holds pickled "
                             "objects, which are not read)") from None
        raise ValueError(f"DATA {path!r}: {exc}") from None
    except (OSError, KeyError, IndexError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"DATA {path!r}: not a readable waveform or first-mode file "
                         f"({type(exc).__name__}: {exc})") from None


def _load_mode(path: str, cell: int, fps: float, m: int) -> ModeData:
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npz":
        with np.load(path) as data:
            keys = set(data.files)
            if "psi" not in keys:
                return _mode_from_npz(path, data)
    if ext == ".csv" and _header_rows(path):
        with open(path) as f:
            header = [h.strip() for h in f.readline().split(",")]
        if header[:3] == ["s", "amplitude", "phase"]:
            table = np.genfromtxt(path, delimiter=",", skip_header=1)
            return ModeData(table[:, 1] * np.exp(1j * table[:, 2]), table[:, 0], float("nan"))
    wave = load_waveform(path, cell, fps, m)
    # the paper's relative angle γ = ψ − ψ(s₀): the base's own rotation is no part of the beat
    # the models describe (their γ(0) = 0), and first-mode files are relative to it too
    relative = wave.psi - wave.psi[:, :1]
    fm = fundamental_mode(relative, np.arange(wave.psi.shape[0]) * wave.dt)
    return ModeData(fm.mode, wave.s, fm.omega)
