"""The shipped recipe trained on the surrogate rung, on every rung: does a policy trained on
the fast rung that keeps the transient carry to the mechanics?

Plays the policy of ``agents/chemotaxis-surrogate-ppo.yml`` (PPO from scratch on
``model="surrogate"``), the shipped phase-rung policy and the scripted curvature controller
on the same held-out seeds (from 10000; training uses seeds below) of each rung, playing the
policies' mean action.  Prints success rates with 95 % Wilson intervals and mean returns, then
a JSON line::

    .venv/bin/python agents/surrogate_policy.py --episodes surrogate=500 decoupled=50 chemoeh=20

The figures are in docs/training.md ("Training on the surrogate rung").
"""

from __future__ import annotations

import argparse
import json

from flagella_gym.agents.evaluation import compare_policies, rung_counts, summarize_outcomes
from flagella_gym.agents.ranking import wilson_interval
from flagella_gym.agents.training import SHIPPED_POLICY, policy_config
from flagella_gym.strict_json import strict

SURROGATE_POLICY = "flagella_gym/agents/policies/chemotaxis-surrogate-ppo/model.zip"
RUNGS = ("phase", "surrogate", "decoupled", "chemoeh")


def _episodes(items: list[str]) -> dict[str, int]:
    """["chemoeh=20", …] → {"chemoeh": 20, …}; a bad item ends the script, naming it."""
    try:
        return rung_counts(items, "--episodes", RUNGS)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=SURROGATE_POLICY)
    parser.add_argument("--episodes", nargs="+", default=["surrogate=500", "decoupled=50",
                                                          "chemoeh=20"])
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--without", nargs="*", default=[], choices=("shipped", "scripted"),
                        help="leave these controllers out")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    config = policy_config(args.policy)
    if config is None:
        raise SystemExit(f"--policy: no config.json beside {args.policy!r}")
    specs = {"surrogate-ppo": ("trained", args.policy), "shipped": ("trained", SHIPPED_POLICY),
             "scripted": ("scripted", None)}
    specs = {k: v for k, v in specs.items() if k not in args.without}
    report = {"policy": args.policy, "seed": args.seed,
              "trained_on": config.env_kwargs.get("model"), "rungs": {}}
    for rung, n in _episodes(args.episodes).items():
        outcomes = compare_policies(specs, config.env_id, dict(config.env_kwargs, model=rung),
                                    n, args.seed, workers=args.workers)
        report["rungs"][rung] = {}
        for name, out in outcomes.items():
            row = summarize_outcomes(out)
            wins = sum(o.success for o in out)
            row["success_ci"] = list(wilson_interval(wins, len(out)))
            report["rungs"][rung][name] = row
            print(f"{rung:>9} {name:>14}: success {row['success_rate']:.2f} "
                  f"[{row['success_ci'][0]:.2f}, {row['success_ci'][1]:.2f}] of {len(out)}, "
                  f"mean return {row['mean_return']:.2f}", flush=True)
    print(json.dumps(strict(report)))


if __name__ == "__main__":
    main()
