"""A trained surrogate: its spec, basis and network as arrays (:class:`SurrogateWeights`), one
.npz file each (:meth:`SurrogateWeights.save`, :func:`load_weights`), and the shipped one
(:func:`default_weights`; :func:`weights_for` finds the one an env needs or says what to run).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sweeps.store import atomic_write
from .spec import FORMAT, StaleSurrogateError, SurrogateSpec

__all__ = ["SurrogateWeights", "load_weights", "shared_weights", "default_weights", "weights_for",
           "DEFAULT_WEIGHTS", "BUILD_HINT"]

DEFAULT_WEIGHTS = Path(__file__).parent / "data" / "bull-sperm.npz"
BUILD_HINT = ("build one with `flagella-gym surrogate-build --store STORE --out FILE` for the "
              "parameters and spans you need and serve it with "
              "flagella_gym.rungs.surrogate.use_weights(FILE) (docs/surrogate.md)")

#: surrogates already read, by (path, modification time): one object per file
_LOADED: dict[tuple[str, float], "SurrogateWeights"] = {}


@dataclass(frozen=True, eq=False)
class SurrogateWeights:
    """Everything the surrogate's kernel reads (module :mod:`.training` says how it is fitted).

    Attributes:
        spec: what it was built from.
        mean, scale: (n,) the RD state's mean and per-unknown scale (n = 3m, interleaved
            (γ, n⁺, n⁻) per node); basis: (d, n) orthonormal rows: z = ((y − mean)/scale)·basisᵀ.
        weights, biases: the map's three layers, weights (in, out) and biases (out,).
        z_scale, step_scale: (d,) spreads of z (input scaling) and of one step's change
            (output scaling).
        start: (16, d) z of the base cycle's cached snapshots (an env's starting states).
        left_out: fraction of the scaled state's variance outside the basis.
    """

    spec: SurrogateSpec
    mean: np.ndarray
    scale: np.ndarray
    basis: np.ndarray
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    z_scale: np.ndarray
    step_scale: np.ndarray
    start: np.ndarray
    left_out: float

    @property
    def key(self) -> str:
        return self.spec.key()

    def save(self, path: str | Path) -> None:
        """Write to ``path`` (.npz, atomically)."""
        header = json.dumps({"format": FORMAT, "key": self.key, "spec": self.spec.as_dict(),
                             "left_out": self.left_out}, sort_keys=True)
        arrays = {"header": np.array(header), "mean": self.mean, "scale": self.scale,
                  "basis": self.basis, "z_scale": self.z_scale, "step_scale": self.step_scale,
                  "start": self.start,
                  **{f"weight{i}": w for i, w in enumerate(self.weights)},
                  **{f"bias{i}": b for i, b in enumerate(self.biases)}}
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write(str(path), lambda tmp: np.savez_compressed(tmp, **arrays))


def load_weights(path: str | Path, spec: SurrogateSpec | None = None) -> SurrogateWeights:
    """Read a surrogate; if ``spec`` is given it must be the spec it was built from
    (StaleSurrogateError saying what differs otherwise)."""
    with np.load(path) as data:
        header = json.loads(str(data["header"]))
        if header.get("format") != FORMAT:
            raise StaleSurrogateError(f"surrogate {path}: format {header.get('format')!r}, "
                                      f"this version reads format {FORMAT}; {BUILD_HINT}")
        stored = SurrogateSpec.from_dict(header["spec"])
        if stored.key() != header["key"]:
            raise StaleSurrogateError(f"surrogate {path}: its key does not match its own "
                                      f"header (edited or corrupted); {BUILD_HINT}")
        if spec is not None and spec.key() != stored.key():
            asked, held = spec.as_dict(), stored.as_dict()
            diff = {k: (asked[k], held[k]) for k in asked if asked[k] != held[k]}
            raise StaleSurrogateError(f"surrogate {path} was built from another spec (asked, "
                                      f"stored): {diff}; {BUILD_HINT}")
        layers = sum(1 for k in data.files if k.startswith("weight"))
        return SurrogateWeights(
            spec=stored, mean=data["mean"], scale=data["scale"], basis=data["basis"],
            weights=tuple(data[f"weight{i}"] for i in range(layers)),
            biases=tuple(data[f"bias{i}"] for i in range(layers)),
            z_scale=data["z_scale"], step_scale=data["step_scale"], start=data["start"],
            left_out=float(header["left_out"]))


def _load_shared(path: Path) -> SurrogateWeights:
    key = (str(Path(path).resolve()), Path(path).stat().st_mtime)
    if key not in _LOADED:
        _LOADED[key] = load_weights(path)
    return _LOADED[key]


def shared_weights(path: str | Path) -> SurrogateWeights:
    """The surrogate in ``path``, read once per process (and again if the file changes)."""
    return _load_shared(Path(path))


def default_weights() -> SurrogateWeights:
    """The shipped surrogate (bull sperm, the env's default spans)."""
    return _load_shared(DEFAULT_WEIGHTS)


def weights_for(params, points: int, rtol: float, activity_span: float,
                max_curvature: float, path: str | Path | None = None) -> SurrogateWeights:
    """The surrogate for an env's base ``params``, ``points``, ``rtol`` and spans: ``path``
    (a file from ``flagella-gym surrogate-build``) or the shipped one.  It serves the swimmer,
    nodes and tolerance it was trained on, with spans up to its own (it takes physical
    controls, so a narrower span is a part of its range); StaleSurrogateError (a ValueError)
    saying what differs and what to run otherwise."""
    weights = shared_weights(path) if path is not None else default_weights()
    s = weights.spec
    same = {"params": (params, s.params), "points": (points, s.points), "rtol": (rtol, s.rtol)}
    wider = {"activity_span": (activity_span, s.activity_span),
             "max_curvature": (max_curvature, s.max_curvature)}
    diff = [f"{k}={asked!r} (trained on {held!r})" for k, (asked, held) in same.items()
            if asked != held]
    diff += [f"{k}={asked!r} (trained up to {held!r})" for k, (asked, held) in wider.items()
             if asked > held * (1 + 1e-12)]
    if diff:
        raise StaleSurrogateError("model='surrogate' cannot serve " + ", ".join(diff)
                                  + f"; {BUILD_HINT}")
    return weights
