"""Feed-forward against recurrent PPO on the sensing-noise chemotaxis task, on paired seeds.

With receptor noise (``sensing_noise``) one control interval's concentration change says
little; a policy with memory can average it over several.  This script plays two trained
policies -- by default the runs of ``agents/chemotaxis-noise-ppo.yml`` and
``agents/chemotaxis-noise-lstm.yml`` -- and the scripted controller on the same held-out
seeds, on each rung asked for, and prints success rates with 95 % Wilson intervals and the
paired difference recurrent − feed-forward with a 95 % bootstrap interval (then a JSON line)::

    ./run train --config agents/chemotaxis-noise-ppo.yml --out runs/noise-ppo
    ./run train --config agents/chemotaxis-noise-lstm.yml --out runs/noise-lstm
    .venv/bin/python agents/noise_memory.py --episodes 200 --models phase decoupled
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from flagella_gym.agents.evaluation import compare_policies, summarize_outcomes
from flagella_gym.agents.ranking import paired_difference, wilson_interval
from flagella_gym.agents.training import policy_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--feed-forward", default="runs/noise-ppo/model.zip")
    parser.add_argument("--recurrent", default="runs/noise-lstm/model.zip")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=10_000, help="first held-out seed")
    parser.add_argument("--models", nargs="+", default=["phase"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    config = policy_config(args.feed_forward)
    if config is None or policy_config(args.recurrent) is None:
        raise SystemExit("both policies need the config.json of their run folder beside them")
    report = {"episodes": args.episodes, "seed": args.seed,
              "sensing_noise": config.env_kwargs.get("sensing_noise", 0.0), "rungs": {}}
    for model in args.models:
        env_kwargs = dict(config.env_kwargs, model=model)
        results = compare_policies({"feed-forward": ("trained", args.feed_forward),
                                    "recurrent": ("trained", args.recurrent),
                                    "scripted": ("scripted", None)},
                                   config.env_id, env_kwargs, args.episodes, args.seed,
                                   workers=args.workers, progress=True)
        rung = {}
        for name, outcomes in results.items():
            summary = summarize_outcomes(outcomes)
            ok = sum(o.success for o in outcomes)
            summary["success_ci95"] = wilson_interval(ok, len(outcomes))
            rung[name] = summary
        success = {name: np.array([o.success for o in out]) for name, out in results.items()}
        rung["recurrent_minus_feed_forward"] = paired_difference(success["feed-forward"],
                                                                 success["recurrent"])
        report["rungs"][model] = rung
        print(f"\n{model}, σ = {report['sensing_noise']}, {args.episodes} paired seeds")
        for name in ("feed-forward", "recurrent", "scripted"):
            low, high = rung[name]["success_ci95"]
            print(f"  {name:13s} success {rung[name]['success_rate']:.2f} "
                  f"[{low:.2f}, {high:.2f}], mean return {rung[name]['mean_return']:.2f}")
        mean, low, high = rung["recurrent_minus_feed_forward"]
        print(f"  recurrent − feed-forward: {mean:+.3f} [{low:+.3f}, {high:+.3f}]")
    print(json.dumps(report))


if __name__ == "__main__":
    main()
