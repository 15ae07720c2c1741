"""Fitting the surrogate's flow map to the decoupled switch data (torch, CPU, one thread).

1. **Basis.** Each field of the RD state is scaled by its spread (γ by its sd, n⁺ and n⁻ by
   theirs: the motor fractions vary ten times less than γ); the ``latent`` leading principal
   components of the scaled training states are the map's state z (24 keep all but 1 % of the
   variance; the rest is the motor fronts' fine structure, which the shape barely feels).
2. **Map.** z ← z + s_Δ ⊙ f([z / s_z, a, c]), f a two-hidden-layer SiLU network, s_z and s_Δ
   the spreads of z and of one step's change: one call is one ``step`` τ at a held control.
3. **Loss.** The squared error of z summed over its components (the scaled state's squared
   error inside the basis), averaged along rollouts of k steps from data states, k growing by
   the spec's ``rollout`` curriculum: one-step fitting alone drifts in phase within a few
   periods; rollouts of about two beat periods (64 steps, 6.4 τ) keep the phase.  Adam with
   a learning rate decayed from LEARNING_RATE + FINAL_LR to FINAL_LR on a cosine, gradient
   norm clipped at 1.

Deterministic: the spec's seed fixes the weights' start and every batch, and torch runs on one
thread, so one spec gives the same weights bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from .spec import SurrogateSpec
from .weights import SurrogateWeights

__all__ = ["principal_basis", "train_surrogate"]

#: the learning rate's cosine part, and the floor it decays to
LEARNING_RATE = 1e-3
FINAL_LR = 2e-5


def principal_basis(states: np.ndarray, latent: int) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray, float]:
    """Mean (n,), per-unknown scale (n,), basis (latent, n) of RD states (T, n) interleaved
    (γ, n⁺, n⁻) per node, and the fraction of the scaled variance the basis leaves out."""
    states = np.asarray(states, np.float64)
    scale = np.empty(states.shape[1])
    for k in range(3):
        scale[k::3] = states[:, k::3].std()
    mean = states.mean(axis=0)
    _, sv, vt = np.linalg.svd((states - mean) / scale, full_matrices=False)
    left_out = 1.0 - float(np.sum(sv[:latent] ** 2) / np.sum(sv ** 2))
    return mean, scale, vt[:latent].copy(), left_out


def train_surrogate(spec: SurrogateSpec, sequences: list[dict], start_states: np.ndarray,
                    log: Callable[[str], None] = print) -> SurrogateWeights:
    """The surrogate of ``spec`` fitted to training ``sequences`` (:mod:`.switch_data`);
    ``start_states`` (16, n): the base cycle's snapshots, where envs start."""
    import torch  # training only: the rung itself runs on numba

    torch.set_num_threads(1)
    torch.manual_seed(spec.seed)
    rng = np.random.default_rng(spec.seed)
    states = np.concatenate([s["y"][::4] for s in sequences])
    mean, scale, basis, left_out = principal_basis(states, spec.latent)
    log(f"basis: {spec.latent} components leave out {left_out:.4f} of the scaled variance")

    def encode(y: np.ndarray) -> np.ndarray:
        return ((np.asarray(y, np.float64) - mean) / scale) @ basis.T

    z = [torch.tensor(encode(s["y"]), dtype=torch.float32) for s in sequences]
    u = [torch.tensor(s["u"], dtype=torch.float32) for s in sequences]
    z_sd = torch.cat(z).std(0)
    dz_sd = torch.cat([a[1:] - a[:-1] for a in z]).std(0)
    d, w = spec.latent, spec.width
    net = torch.nn.Sequential(torch.nn.Linear(d + 2, w), torch.nn.SiLU(),
                              torch.nn.Linear(w, w), torch.nn.SiLU(), torch.nn.Linear(w, d))
    opt = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    lengths = np.array([len(a) for a in u])

    def step(zk, uk):
        return zk + dz_sd * net(torch.cat([zk / z_sd, uk], -1))

    def batch(k: int, size: int):
        rows = rng.integers(len(z), size=size)
        starts = [int(rng.integers(lengths[r] - k)) for r in rows]
        z0 = torch.stack([z[r][j] for r, j in zip(rows, starts)])
        zt = torch.stack([z[r][j + 1:j + 1 + k] for r, j in zip(rows, starts)])
        ut = torch.stack([u[r][j:j + k] for r, j in zip(rows, starts)])
        return z0, ut, zt

    t0 = time.perf_counter()
    for it in range(spec.iterations):
        frac = it / spec.iterations
        k = next(steps for steps, until in spec.rollout if frac < until)
        for group in opt.param_groups:
            group["lr"] = LEARNING_RATE * 0.5 * (1 + math.cos(math.pi * frac)) + FINAL_LR
        z0, ut, zt = batch(k, 256 if k <= 8 else 64)
        zk, loss = z0, 0.0
        for j in range(k):
            zk = step(zk, ut[:, j])
            loss = loss + ((zk - zt[:, j]) ** 2).sum(-1).mean()
        loss = loss / k
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()
        if (it + 1) % 2000 == 0:
            log(f"  iteration {it + 1}/{spec.iterations}, rollout {k}: loss {loss.item():.4g} "
                f"({time.perf_counter() - t0:.0f} s)")
    layers = [m for m in net if isinstance(m, torch.nn.Linear)]
    return SurrogateWeights(
        spec=spec, mean=mean, scale=scale, basis=basis,
        weights=tuple(m.weight.detach().double().numpy().T.copy() for m in layers),
        biases=tuple(m.bias.detach().double().numpy().copy() for m in layers),
        z_scale=z_sd.double().numpy(), step_scale=dz_sd.double().numpy(),
        start=encode(start_states), left_out=left_out)
