"""Why the mechanistic rungs disagree on the scripted chemotaxis controller
(docs/policy-fidelity.md).

1. Turning rate and speed at constant asymmetry on each rung, with the shipped policy's task
   settings (2 τ decisions): the heading's least-squares slope over 40 τ after 10 τ.
2. The scripted controller on the decoupled rung on the report's first 20 seeds, with the
   asymmetry's reach (`max_curvature`) at 1.0 and at 1.1, the factor by which chemoEH turns
   faster than the decoupled rung at the same asymmetry.

    .venv/bin/python examples/rung_disagreement.py [--rungs phase,decoupled,chemoeh]
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

import flagella_gym  # noqa: F401  (registers the env ids)
from flagella_gym.agents.evaluation import compare_policies, summarize_outcomes

ASYMMETRIES = (-1.0, -0.5, -0.25, 0.0, 0.25, 0.5)


def steady_turning(model: str, asymmetry: float, steps: int = 25, settle: int = 5,
                   seed: int = 3) -> tuple[float, float]:
    """(turning rate in rad/τ, chord speed in L/τ) at activity 0 and constant ``asymmetry``,
    from the head's heading and positions at the 2 τ decisions after ``settle`` of them."""
    env = gym.make("flagella_gym/Chemotaxis-v0", model=model, control_interval=2.0,
                   max_time=1e4, domain_radius=1e4, source_distance=(50.0, 60.0))
    env.reset(seed=seed)
    heading, time, position = [], [], []
    for _ in range(steps):
        *_, info = env.step(np.array([0.0, asymmetry], np.float32))
        heading.append(info["heading"])
        time.append(info["time"])
        position.append(info["head_position"])
    h, t, p = np.unwrap(heading)[settle:], np.array(time)[settle:], np.array(position)[settle:]
    rate = float(np.polyfit(t, h, 1)[0])
    speed = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() / (t[-1] - t[0]))
    return rate, speed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rungs", default="phase,decoupled,chemoeh")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    report: dict = {"turning": {}, "scripted_on_decoupled": {}}
    for model in args.rungs.split(","):
        for a in ASYMMETRIES:
            rate, speed = steady_turning(model, a)
            report["turning"].setdefault(model, {})[str(a)] = {"rad_per_tau": rate,
                                                              "speed": speed}
            print(f"{model:9s} asymmetry {a:+.2f}: turning {rate:+.4f} rad/τ, "
                  f"speed {speed:.4f} L/τ", flush=True)
    for reach in (1.0, 1.1):
        out = compare_policies({"scripted": ("scripted", None)}, "flagella_gym/Chemotaxis-v0",
                               {"model": "decoupled", "control_interval": 2.0,
                                "max_curvature": reach}, 20, 10_000, workers=args.workers)
        success = summarize_outcomes(out["scripted"])["success_rate"]
        report["scripted_on_decoupled"][str(reach)] = success
        print(f"scripted on decoupled, max_curvature {reach}: success {success:.2f} "
              "on seeds 10000-10019", flush=True)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
