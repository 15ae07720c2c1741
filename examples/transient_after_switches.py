"""Why the phase rung cannot follow a path under fast switching: the beat's phase after a
switch, and what a fitted kick response does and does not fix (docs/phase-model.md, "Why
the transient is hard" and "Tried").

Runs the decoupled swimmer and the phase model side by side under random (activity,
asymmetry) controls held 2 τ for 100 τ (the fidelity bench's sequences, on training seeds
below its held-out ones), recording both every 0.1 τ, then

1. estimates the decoupled beat's phase from its shear field (the best match of γ minus its
   static bend on the C = 0 cycle at the current activity) and the phase model's the same
   way, and prints the RMS phase difference against time;
2. asks how predictable the phase is per hold: a small network predicts the change of the
   phase difference over a hold from the phase model's state and the controls, and (an
   oracle) the decoupled beat's own phase advance from its own estimated phase and bend;
3. fits the head-frame velocity the phase model misses after a switch as a sum of kernel
   responses to the switches (ridge least squares, 70 % of the sequences) and reports the
   motion statistics and pathwise errors on the other 30 %, with and without it.

::

    .venv/bin/python examples/transient_after_switches.py --sequences 60 --cache runs/transient
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from flagella_gym.bench.fidelity import distribution_report, motion_statistics, sequence_start
from flagella_gym.phase import PhaseSwimmers, default_tables
from flagella_gym.phase import fidelity_cases as F
from flagella_gym.simulation.driver import Simulation
from flagella_gym.simulation.limit_cycle import limit_cycle, place

HOLD, DURATION, DT = 2.0, 100.0, 0.1
SUB = round(HOLD / DT)          # records per hold
PHASES = 512                    # phase resolution of the estimate
#: printed label -> the bench's statistic (bench/fidelity.py: distribution_report)
LABELS = {"path length": "path_length_rel_err", "net displacement": "net_displacement_rel_err",
          "20 τ heading sd": "heading_sd_rel_err", "RMS turning rate": "rms_turn_rate_rel_err"}


def record(tables, seed: int, cache: str) -> dict:
    """Poses (S·SUB+1, 3) of both models, the decoupled γ (…, 51) and the phase model's φ
    and ũ every DT τ under the seed's controls (S, 3); cached as ``seq{seed}.npz``."""
    path = os.path.join(cache, f"seq{seed}.npz")
    if os.path.exists(path):
        return dict(np.load(path))
    spec = tables.spec
    ctrl = F.random_controls(seed, round(DURATION / HOLD), (True, True, False))
    snap, heading = sequence_start(seed)
    cycle = limit_cycle("decoupled", spec.params, spec.options(), settle=spec.settle)
    sim = Simulation.restore(place(cycle.snapshots[snap], 0.0, 0.0, heading))
    t0 = sim.t
    poses, gamma = [sim.pose], [sim.fields()["gamma"]]
    for k, u in enumerate(ctrl):
        sim.set_params(spec.point_params(*u))
        for j in range(SUB):
            sim.advance(t0 + k * HOLD + (j + 1) * DT)
            poses.append(sim.pose)
            gamma.append(sim.fields()["gamma"])
    ps = PhaseSwimmers(tables, 1)
    ps.reset(np.ones(1, bool), np.array([snap / 16]), np.array([[0.0, 0.0, heading]]))
    pp, ph, eff = [ps.pose[0].copy()], [ps.phase[0]], [ps.effective[0].copy()]
    for u in ctrl:
        for _ in range(SUB):
            ps.step(F.physical(tables, u[None, :]), DT)
            pp.append(ps.pose[0].copy())
            ph.append(ps.phase[0])
            eff.append(ps.effective[0].copy())
    out = {"ctrl": ctrl, "ref_pose": np.array(poses), "ref_gamma": np.array(gamma),
           "ph_pose": np.array(pp), "ph_phase": np.array(ph), "ph_eff": np.array(eff)}
    np.savez(path, **out)
    return out


class PhaseEstimate:
    """The phase of a shear field γ (51,) on the C = 0 cycle at activity a: γ's static bend
    (its s-component) removed, the best of PHASES phases of the table's cycle."""

    def __init__(self, tables):
        self.ps = PhaseSwimmers(tables, PHASES)
        self.s = np.linspace(0.0, 1.0, tables.spec.points)
        self.cycles: dict[float, np.ndarray] = {}

    def _unbent(self, g: np.ndarray) -> np.ndarray:
        return g - np.outer(g @ self.s / (self.s @ self.s), self.s)

    def _cycle(self, a: float) -> np.ndarray:
        if a not in self.cycles:
            self.ps.effective[:] = [a, 0.0, 0.0]
            self.ps.phase[:] = np.arange(PHASES) / PHASES
            self.cycles[a] = self._unbent(self.ps.fields(np.arange(self.s.size))["gamma"])
        return self.cycles[a]

    def __call__(self, gamma: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Phases (T,) of gamma (T, 51) at activities a (T,), and the static bends (T,)."""
        psi = np.empty(len(gamma))
        a = np.round(a, 3)
        for value in np.unique(a):
            rows = a == value
            g, cyc = self._unbent(gamma[rows]), self._cycle(float(value))
            err = (g ** 2).sum(1)[:, None] - 2 * g @ cyc.T + (cyc ** 2).sum(1)[None, :]
            psi[rows] = np.argmin(err, axis=1) / PHASES
        return psi, gamma @ self.s / (self.s @ self.s)


def wrap(x: np.ndarray) -> np.ndarray:
    """Phase differences into [-1/2, 1/2)."""
    return np.mod(x + 0.5, 1.0) - 0.5


def lag(a: np.ndarray, k: int) -> np.ndarray:
    return np.concatenate([np.zeros((k,) + a.shape[1:]), a[:-k]]) if k else a


def harmonics(p: np.ndarray, n: int = 3) -> list[np.ndarray]:
    return [f(2 * np.pi * h * p) for h in range(1, n + 1) for f in (np.cos, np.sin)]


def network(X: np.ndarray, Y: np.ndarray, split: int, epochs: int) -> np.ndarray:
    """Held-out predictions (rows from ``split`` on) of a 2 × 128 tanh network fitted on the
    rows before it for ``epochs`` full-batch Adam steps (seeded; the epochs are fixed, not
    chosen on the held-out rows)."""
    import torch
    torch.manual_seed(0)
    Xt, Yt = torch.tensor(X, dtype=torch.float32), torch.tensor(Y, dtype=torch.float32)
    net = torch.nn.Sequential(torch.nn.Linear(X.shape[1], 128), torch.nn.Tanh(),
                              torch.nn.Linear(128, 128), torch.nn.Tanh(),
                              torch.nn.Linear(128, Y.shape[1]))
    opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-4)
    for _ in range(epochs):
        opt.zero_grad()
        ((net(Xt[:split]) - Yt[:split]) ** 2).mean().backward()
        opt.step()
    with torch.no_grad():
        return net(Xt[split:]).numpy()


def wobble(tables) -> float:
    """Half the range (rad) of the head angle's oscillation about its trend over 4 τ of the
    base cycle: how much heading a phase error costs."""
    ps = PhaseSwimmers(tables, 1)
    ps.reset(np.ones(1, bool), np.zeros(1), np.zeros((1, 3)))
    base = F.physical(tables, np.zeros((1, 3)))
    t = np.arange(400) * 0.01
    theta = np.empty(t.size)
    for k in range(t.size):
        ps.step(base, 0.01)
        theta[k] = ps.pose[0, 2]
    rest = theta - np.polyval(np.polyfit(t, theta, 1), t)
    return float(rest.max() - rest.min()) / 2


def phase_loss(runs: list[dict], estimates: list[tuple], train: int) -> None:
    """Parts 1 and 2 of the module docstring."""
    diff = np.array([wrap(ref - ph) for ref, ph, _ in estimates])
    times = (0, 10, 50, 100, 200, 400, 1000)
    print("RMS phase difference (periods) at t =",
          ", ".join(f"{k * DT:.0f} τ: {np.sqrt(np.mean(diff[:, k] ** 2)):.3f}" for k in times))
    X, Y, Xo, Yo = [], [], [], []
    for run, (ref, ph, bend), d in zip(runs, estimates, diff):
        ctrl = run["ctrl"]
        p = run["ph_phase"][::SUB][:-1]
        X.append(np.column_stack([ctrl[:, :2], lag(ctrl, 1)[:, :2], lag(ctrl, 2)[:, :2],
                                  lag(ctrl, 3)[:, :2], *harmonics(p), *harmonics(lag(p, 1))]))
        Y.append(wrap(np.diff(d[::SUB]))[:, None])
        q, b = ref[::SUB][:-1], bend[::SUB][:-1]
        Xo.append(np.column_stack([ctrl[:, :2], lag(ctrl, 1)[:, :2], lag(ctrl, 2)[:, :2], b,
                                   lag(b, 1), *harmonics(q), *harmonics(lag(q, 1))]))
        advance = 2 * np.pi * np.mod(np.diff(ref[::SUB]), 1.0)
        Yo.append(np.column_stack([np.cos(advance), np.sin(advance)]))
    split = train * round(DURATION / HOLD)
    Y = np.concatenate(Y)
    held = Y[split:, 0]
    r2 = 1 - np.mean((network(np.concatenate(X), Y, split, 250)[:, 0] - held) ** 2) / held.var()
    print(f"phase difference per hold: sd {Y.std():.3f} of a period; a network on the phase "
          f"model's state and the controls predicts it with held-out R² {r2:.2f}")
    Xo, Yo = np.concatenate(Xo), np.concatenate(Yo)
    got = network(Xo, Yo, split, 500)
    err = np.abs(wrap((np.arctan2(got[:, 1], got[:, 0])
                       - np.arctan2(Yo[split:, 1], Yo[split:, 0])) / (2 * np.pi)))
    print(f"oracle, from the beat's own phase and bend: the hold's phase advance to "
          f"{np.median(err):.3f} of a period (median; RMS {np.sqrt(np.mean(err ** 2)):.3f}) "
          f"on {len(err)} held-out holds, trained on {split}")


# -- part 3: the kick response -------------------------------------------------------------

def kernels(t: np.ndarray, rates, oscillations) -> np.ndarray:
    """(T, K) responses at times t (T,) since a switch: e^{−σt}, and e^{−σt}(cos, sin) ωt."""
    ks = [np.exp(-s * t) for s in rates]
    for s, w in oscillations:
        ks += [np.exp(-s * t) * np.cos(w * t), np.exp(-s * t) * np.sin(w * t)]
    return np.stack(ks, 1)


def switch_features(phi: float, before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """30 features of a switch at phase φ from control ``before`` to ``after`` (3,): the
    steps Δa, Δc times (1, harmonics 1-2 of φ) times (1, a, c after)."""
    step = after - before
    beat = [1.0, *[f(2 * np.pi * h * phi) for h in (1, 2) for f in (np.cos, np.sin)]]
    return np.array([d * b * q for d in step[:2] for b in beat for q in (1.0, *after[:2])])


def kick_design(run: dict, rates, oscillations, harmonics_out: int) -> np.ndarray:
    """Regressors (T, 30·K·Q) of the velocity correction at the mid-points of the records."""
    ctrl, phase = run["ctrl"], run["ph_phase"]
    T = len(ctrl) * SUB
    mid = (np.arange(T) + 0.5) * DT
    mods = np.column_stack([np.ones(T), *harmonics(phase[:-1], harmonics_out)])
    K = len(rates) + 2 * len(oscillations)
    X = np.zeros((T, 30, K, mods.shape[1]))
    before = np.zeros(3)
    for j, u in enumerate(ctrl):
        since = mid - j * HOLD
        rows = since > 0
        g = switch_features(phase[j * SUB], before, u)
        X[rows] += (g[None, :, None, None] * kernels(since[rows], rates, oscillations)[:, None, :, None]
                    * mods[rows][:, None, None, :])
        before = u
    return X.reshape(T, -1)


def body_velocity(poses: np.ndarray) -> np.ndarray:
    """Head-frame (U_x, U_y, Ω) (T, 3) between records of poses (T+1, 3)."""
    d = np.diff(poses[:, :2], axis=0)
    th = 0.5 * (poses[1:, 2] + poses[:-1, 2])
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                            np.diff(poses[:, 2])]) / DT


def integrate(start: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Poses (T+1, 3) from ``start`` (3,) under head-frame velocities (T, 3), midpoint rule."""
    out = [start.copy()]
    for v in velocity:
        x, y, th = out[-1]
        mid = th + 0.5 * v[2] * DT
        c, s = np.cos(mid), np.sin(mid)
        out.append(np.array([x + (c * v[0] - s * v[1]) * DT, y + (s * v[0] + c * v[1]) * DT,
                             th + v[2] * DT]))
    return np.array(out)


def at_switches(poses: np.ndarray, eps: float) -> dict:
    """Poses (T+1, 3) recorded every DT τ as the bench's path at every switch: ``poses`` and
    ``heads`` (:func:`~flagella_gym.phase.fidelity_cases.mechanistic_path`'s layout)."""
    return {"poses": poses[::SUB], "heads": F.head_of(poses[::SUB], eps)}


def kick_response(runs: list[dict], train: int, eps: float) -> None:
    """Part 3 of the module docstring, for three kernel sets."""
    sets = {"2 decays, 3 oscillations": ([0.5, 1.5], [(0.3, 2 * np.pi / p) for p in (3, 5, 7)], 1),
            "5 decays, 6 oscillations": ([0.25, 0.5, 1, 2, 4],
                                         [(s, 2 * np.pi / p) for s in (0.2, 0.5) for p in (3, 5, 7)], 1),
            "the same, 2 beat harmonics": ([0.25, 0.5, 1, 2, 4],
                                           [(s, 2 * np.pi / p) for s in (0.2, 0.5) for p in (3, 5, 7)], 2)}
    ref = [r["ref_pose"] for r in runs[train:]]
    plain = [r["ph_pose"] for r in runs[train:]]

    def show(name: str, poses: list[np.ndarray]) -> None:
        seq = []
        for p, r in zip(poses, ref):
            case = {"ref": at_switches(r, eps), "phase": at_switches(p, eps)}
            case["path_rel_err"], case["heading_err"] = F.path_gap(case["phase"], case["ref"])
            seq.append(case)
        got = distribution_report(seq, motion_statistics(seq, HOLD, 20.0))
        stats = ", ".join(f"{label} {100 * got[key]:+.0f} %" for label, key in LABELS.items())
        print(f"  {name}: {stats}; median end error {got['median_path_rel_err']:.3f} of the "
              f"path, heading {got['median_heading_err']:.2f} rad")

    print(f"held-out sequences: {len(ref)}; against the decoupled model")
    show("phase model", plain)
    for name, (rates, oscillations, nh) in sets.items():
        X = [kick_design(r, rates, oscillations, nh) for r in runs]
        Y = [body_velocity(r["ref_pose"]) - body_velocity(r["ph_pose"]) for r in runs]
        A, B = np.concatenate(X[:train]), np.concatenate(Y[:train])
        G = A.T @ A
        W = np.linalg.solve(G + 1e-3 * np.trace(G) / len(G) * np.eye(len(G)), A.T @ B)
        show(f"with the kick response ({name})",
             [integrate(r["ph_pose"][0], body_velocity(r["ph_pose"]) + x @ W)
              for r, x in zip(runs[train:], X[train:])])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0, help="first seed (the bench's held-out "
                        "sequences start at 1000)")
    parser.add_argument("--cache", default=os.path.join("runs", "transient"))
    args = parser.parse_args()
    os.makedirs(args.cache, exist_ok=True)
    tables = default_tables()
    runs = [record(tables, args.seed + i, args.cache) for i in range(args.sequences)]
    train = int(0.7 * args.sequences)
    estimate = PhaseEstimate(tables)
    estimates = []
    for run in runs:
        a = np.concatenate([[0.0], np.repeat(run["ctrl"][:, 0], SUB)])
        ref, bend = estimate(run["ref_gamma"], a)
        model = PhaseSwimmers(tables, len(a))
        model.phase[:], model.effective[:] = run["ph_phase"], run["ph_eff"]
        ph, _ = estimate(model.fields(np.arange(tables.spec.points))["gamma"], a)
        estimates.append((ref, ph, bend))
    print(f"the head angle wobbles by ±{wobble(tables):.2f} rad with the beat (base cycle)")
    phase_loss(runs, estimates, train)
    kick_response(runs, train, tables.spec.params.head_major)


if __name__ == "__main__":
    main()
