"""How fast chemoEH's beat takes a new sperm number: the transient constants of the phase
rung's chemoEH viscosity table, fitted to steps in Sp up and down.

chemoEH starts on its limit cycle at Sp_from (snapshot 0, at the origin), Sp jumps to Sp_to,
and the head's speed is measured in windows of ``--window`` τ (4: about a beat).  The phase
model starts at the same beat phase on its own Sp_from cycle and takes the same step with the
viscosity axis' relaxation time τ_v set to each candidate.  Printed per direction: the RMS
speed error over the windows and steps for every τ_v (docs/phase-model.md, "Beyond the
decoupling region"; the shipped table uses the best of each, rising and falling)::

    .venv/bin/python examples/viscosity_step_response.py
"""

from __future__ import annotations

import argparse

import numpy as np

from flagella_gym.phase import default_tables, viscosity_spec
from flagella_gym.phase.fidelity_cases import cycle_phase, head_of, physical
from flagella_gym.phase.swimmer import PhaseSwimmers
from flagella_gym.simulation.driver import Simulation
from flagella_gym.simulation.limit_cycle import limit_cycle, place

#: (Sp_from, Sp_to) × Sp_base: steps up past the decoupling region, and back down
RISING = ((1, 4), (1, 5), (1, 6), (1, 7), (1, 8))
FALLING = ((8, 0.5), (8, 2), (8, 4), (8, 5), (6, 2), (7, 3), (5, 1), (7, 1))


def _v(sp: float, tables) -> float:
    return float(np.log(sp) / np.log(tables.spec.viscosity_span))


def chemoeh_speeds(tables, sp_from: float, sp_to: float, window: float, windows: int):
    """chemoEH's head speed (L/τ) in each window after the step, and the step's start phase
    on the table's Sp_from cycle."""
    spec, eps = tables.spec, tables.spec.params.head_major
    cycle = limit_cycle("chemoeh", spec.point_params(0, 0, _v(sp_from, tables)),
                        spec.options(), settle=spec.settle)
    nodes = np.rint(np.linspace(0, spec.points - 1, 9)[1:]).astype(int)
    probe = Simulation.restore(cycle.snapshots[0])
    gamma = []
    for j in range(32):
        if j:
            probe.advance(cycle.snapshots[0].t + j * cycle.period / 32)
        gamma.append(probe.fields()["gamma"][nodes])
    phase = cycle_phase(tables, np.array([0, 0, _v(sp_from, tables)]), np.array(gamma), nodes)
    sim = Simulation.restore(place(cycle.snapshots[0], 0.0, 0.0, 0.0))
    t0 = sim.t
    sim.set_params(spec.point_params(0, 0, _v(sp_to, tables)))
    heads = [head_of(sim.pose, eps)]
    for k in range(windows):
        sim.advance(t0 + (k + 1) * window)
        heads.append(head_of(sim.pose, eps))
    return np.hypot(*np.diff(np.array(heads), axis=0).T) / window, phase


def phase_speeds(tables, sp_from, sp_to, phase, tau_v, window, windows):
    """The phase model's speeds over the same windows, with τ_v both ways."""
    times = (*tables.spec.relaxation[:2], tau_v)
    ps = PhaseSwimmers(tables, 1, relaxation=times, phase_relaxation=times,
                       falling_relaxation=times)
    start = physical(tables, np.array([[0, 0, _v(sp_from, tables)]]))
    target = physical(tables, np.array([[0, 0, _v(sp_to, tables)]]))
    ps.reset(np.ones(1, bool), np.array([phase]), np.zeros((1, 3)), start)
    eps = tables.spec.params.head_major
    heads = [head_of(ps.pose[0], eps)]
    for _ in range(windows):
        ps.step(target, window)
        heads.append(head_of(ps.pose[0], eps))
    return np.hypot(*np.diff(np.array(heads), axis=0).T) / window


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--window", type=float, default=4.0, help="τ per speed window")
    parser.add_argument("--windows", type=int, default=12)
    parser.add_argument("--taus", type=float, nargs="+", default=[0.3, 1, 2, 4, 8])
    args = parser.parse_args()
    tables = default_tables(viscosity_spec())
    for name, steps in (("rising", RISING), ("falling", FALLING)):
        errors = {tau: [] for tau in args.taus}
        for sp_from, sp_to in steps:
            ref, phase = chemoeh_speeds(tables, sp_from, sp_to, args.window, args.windows)
            for tau in args.taus:
                got = phase_speeds(tables, sp_from, sp_to, phase, tau, args.window,
                                   args.windows)
                errors[tau].append(got - ref)
        rms = {tau: float(np.sqrt(np.mean(np.square(e)))) for tau, e in errors.items()}
        best = min(rms, key=rms.get)
        print(f"{name} steps {steps}: RMS speed error (L/τ) by τ_v: "
              + ", ".join(f"{tau:g}: {r:.5f}" for tau, r in rms.items()) + f"; best {best:g}")


if __name__ == "__main__":
    main()
