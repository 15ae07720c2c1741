"""The sperm-number speed task: a trained policy against the best constant viscosity action,
on paired held-out seeds, on the rungs asked for.

The task (``agents/swim-speed-viscosity-ppo.yml``; Swim-v0's docstring) asks each episode for a
speed drawn from a range that only the viscosity reaches, so a constant action can serve one
target, not all.  The best constant action is found on *training* seeds (0 …) of the training
rung, over a grid of actions; then the policy, that constant and the open-loop lookup (each
episode the constant action whose cycle swims at the target on the training rung,
:class:`~flagella_gym.agents.controllers.SpeedLookupController`: what knowing the speed curve
gives) play the same held-out seeds (10 000 …) on each rung.  Printed: mean return
(−Σ |v − target| over the episode's steps) with 95 % bootstrap intervals, the paired
differences policy − constant and policy − lookup with theirs, and the mean speed miss per
step (L/τ); then a JSON line::

    ./run train --config agents/swim-speed-viscosity-ppo.yml --out runs/speed-viscosity
    .venv/bin/python agents/viscosity_speed.py --models phase chemoeh --episodes 200 \\
        --rung-episodes chemoeh=40     # the shipped policy; --policy runs/…/model.zip
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

import flagella_gym  # noqa: F401  (registers the ids)
from flagella_gym.agents.evaluation import compare_policies, rung_counts
from flagella_gym.agents.ranking import mean_interval, paired_difference
from flagella_gym.agents.training import policy_config

#: the shipped policy of agents/swim-speed-viscosity-ppo.yml
SHIPPED = (Path(flagella_gym.__file__).parent / "agents" / "policies" /
           "swim-speed-viscosity-ppo" / "model.zip")


def best_constant(env_id: str, env_kwargs: dict, actions: np.ndarray, episodes: int,
                  workers: int) -> tuple[float, dict[float, float]]:
    """The constant viscosity action (of ``actions``) with the highest mean return on training
    seeds 0 … ``episodes`` − 1, and every action's mean return."""
    policies = {f"{a:+.3f}": ("constant", {"viscosity": float(a)}) for a in actions}
    results = compare_policies(policies, env_id, env_kwargs, episodes, seed=0, workers=workers,
                               progress=True)
    means = {float(name): float(np.mean([o.episode_return for o in out]))
             for name, out in results.items()}
    return max(means, key=means.get), means


def speed_curve(env_id: str, env_kwargs: dict, actions: np.ndarray,
                settle_steps: int = 5) -> np.ndarray:
    """Speed (L/τ) of the swimmer held at each constant viscosity action of ``actions`` (n,),
    measured through the env: head displacement after the first ``settle_steps`` steps of an
    episode (seed 0) over the time left."""
    env = gym.make(env_id, **env_kwargs)
    speeds = []
    for a in actions:
        env.reset(seed=0)
        action = np.array([a], np.float32)
        for _ in range(settle_steps):
            _, _, _, _, info = env.step(action)
        start, t0, done = info["head_position"], info["time"], False
        while not done:
            _, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        speeds.append(np.hypot(*(info["head_position"] - start)) / (info["time"] - t0))
    env.close()
    return np.array(speeds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(SHIPPED), help="a trained model.zip with "
                        "its run's config.json (default: the shipped speed policy)")
    parser.add_argument("--episodes", type=int, default=200, help="held-out seeds per rung")
    parser.add_argument("--rung-episodes", nargs="*", default=[], metavar="RUNG=N",
                        help="fewer seeds on a slow rung, e.g. chemoeh=40")
    parser.add_argument("--seed", type=int, default=10_000, help="first held-out seed")
    parser.add_argument("--scan-episodes", type=int, default=100,
                        help="training seeds per constant action in the scan")
    parser.add_argument("--scan-actions", type=int, default=41, help="grid of [-1, 1]")
    parser.add_argument("--models", nargs="+", default=["phase", "chemoeh"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    config = policy_config(args.policy)
    if config is None:
        raise SystemExit("the policy needs the config.json of its run folder beside it")
    try:
        per_rung = rung_counts(args.rung_episodes, "--rung-episodes")
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    train_kwargs = dict(config.env_kwargs)
    constant, scan = best_constant(config.env_id, train_kwargs,
                                   np.linspace(-1.0, 1.0, args.scan_actions),
                                   args.scan_episodes, args.workers)
    print(f"best constant viscosity action on {args.scan_episodes} training seeds of "
          f"{train_kwargs.get('model')}: {constant:+.3f} (mean return {scan[constant]:.4f})")
    curve_actions = np.linspace(0.5, 1.0, 41)     # the branch past the decoupling region
    curve = speed_curve(config.env_id, train_kwargs, curve_actions)
    lookup = {"actions": curve_actions.tolist(), "speeds": curve.tolist(),
              "target_high": float(train_kwargs["target_speed"][1])}
    report = {"policy": args.policy, "seed": args.seed, "constant_action": constant,
              "speed_curve": lookup,
              "scan": {f"{a:+.3f}": r for a, r in scan.items()},
              "scan_episodes": args.scan_episodes, "rungs": {}}
    for model in args.models:
        episodes = per_rung.get(model, args.episodes)
        results = compare_policies({"policy": ("trained", args.policy),
                                    "constant": ("constant", {"viscosity": constant}),
                                    "lookup": ("lookup", lookup)},
                                   config.env_id, dict(config.env_kwargs, model=model),
                                   episodes, args.seed, workers=args.workers, progress=True)
        returns = {name: np.array([o.episode_return for o in out])
                   for name, out in results.items()}
        steps = {name: np.array([o.steps for o in out]) for name, out in results.items()}
        rung = {"episodes": episodes,
                "solver_failures": sum(o.solver_failed for out in results.values()
                                       for o in out)}
        for name, r in returns.items():
            rung[name] = {"mean_return": float(r.mean()), "return_ci95": mean_interval(r),
                          "speed_miss": float(np.mean(-r / steps[name]))}
        rung["policy_minus_constant"] = paired_difference(returns["constant"],
                                                          returns["policy"])
        rung["policy_minus_lookup"] = paired_difference(returns["lookup"], returns["policy"])
        report["rungs"][model] = rung
        print(f"\n{model}, {episodes} paired held-out seeds")
        for name in ("policy", "constant", "lookup"):
            low, high = rung[name]["return_ci95"]
            print(f"  {name:9s} mean return {rung[name]['mean_return']:.4f} "
                  f"[{low:.4f}, {high:.4f}], speed miss {rung[name]['speed_miss']:.5f} L/τ")
        for other in ("constant", "lookup"):
            mean, low, high = rung[f"policy_minus_{other}"]
            print(f"  policy − {other}: {mean:+.4f} [{low:+.4f}, {high:+.4f}]")
    print(json.dumps(report))


if __name__ == "__main__":
    main()
