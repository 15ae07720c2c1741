"""The ladder's transfer gap, and how much of it fine-tuning on the mechanics recovers.

Plays the phase-rung policy of ``agents/chemotaxis-short-interval-ppo.yml`` (pretrained) and
the same policy fine-tuned on the decoupled rung (``agents/chemotaxis-short-interval-decoupled-ft.yml``)
on the same held-out seeds of each rung, two ways: playing the mean of the policy's action
distribution (SB3's ``deterministic=True``) and drawing its actions as in training (the
"sampled" policy kind, a generator seeded per episode).  Prints success rates with 95 % Wilson
intervals, the paired difference fine-tuned − pretrained with a 95 % bootstrap interval, and
the share of the gap (pretrained on the phase rung − pretrained on the rung) recovered, with
its bootstrap interval; then a JSON line::

    .venv/bin/python agents/ladder_transfer.py --episodes phase=200 decoupled=30 chemoeh=30
    # the fine-tuning run's checkpoints too (its learning curve in mechanistic steps)
    .venv/bin/python agents/ladder_transfer.py --episodes phase=200 decoupled=30 \
        --modes sampled --checkpoints runs/short-decoupled-ft/checkpoints/model_*_steps.zip

The figures are in docs/training.md ("Along the ladder").
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

from flagella_gym.agents.evaluation import compare_policies, rung_counts, summarize_outcomes
from flagella_gym.agents.ranking import paired_difference, recovered_fraction, wilson_interval
from flagella_gym.agents.training import policy_config
from flagella_gym.strict_json import strict

PRETRAINED = "flagella_gym/agents/policies/chemotaxis-short-interval-ppo/model.zip"
FINE_TUNED = "flagella_gym/agents/policies/chemotaxis-short-interval-decoupled-ft/model.zip"
#: how a trained policy acts: the mean action, or drawn from its distribution
MODES = {"mean": "trained", "sampled": "sampled"}


def _run_config(path: str):
    """The TrainConfig of the run a model.zip (or one of its checkpoints) comes from."""
    found = policy_config(path)
    if found is None and os.path.basename(os.path.dirname(path)) == "checkpoints":
        found = policy_config(os.path.join(os.path.dirname(os.path.dirname(path)), "model.zip"))
    return found


def _episodes(items: list[str]) -> dict[str, int]:
    """["chemoeh=20", …] → {"chemoeh": 20, …}; a bad item ends the script, naming it."""
    try:
        return rung_counts(items, "--episodes", ("phase", "decoupled", "chemoeh"))
    except ValueError as exc:
        raise SystemExit(str(exc)) from None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pretrained", default=PRETRAINED)
    parser.add_argument("--fine-tuned", default=FINE_TUNED)
    parser.add_argument("--episodes", nargs="+", default=["phase=200", "decoupled=30",
                                                          "chemoeh=30"])
    parser.add_argument("--modes", nargs="+", choices=tuple(MODES), default=list(MODES))
    parser.add_argument("--checkpoints", nargs="*", default=[],
                        help="more fine-tuned models to play on the mechanistic rungs (e.g. "
                        "the fine-tuning run's checkpoints), named by file")
    parser.add_argument("--seed", type=int, default=10_000, help="first held-out seed")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    config, tuned = _run_config(args.pretrained), _run_config(args.fine_tuned)
    if config is None or tuned is None:
        raise SystemExit("both policies need their run folder's config.json, beside them or "
                         "one folder up (a run's checkpoints/)")
    same = {k: v for k, v in tuned.env_kwargs.items() if k != "model"}
    if {k: v for k, v in config.env_kwargs.items() if k != "model"} != same:
        raise SystemExit(f"the policies were trained on different tasks: {config.env_kwargs} "
                         f"and {tuned.env_kwargs}")
    episodes = _episodes(args.episodes)
    if "phase" not in episodes:
        raise SystemExit("--episodes: the phase rung (the pretrained policy's own) sets the gap")
    report = {"seed": args.seed, "episodes": episodes, "env_kwargs": config.env_kwargs,
              "modes": {}}
    for mode in args.modes:
        kind = MODES[mode]
        success: dict[str, dict[str, np.ndarray]] = {}
        rows = {}
        for rung, n in episodes.items():
            policies = {"pretrained": (kind, args.pretrained),
                        "fine-tuned": (kind, args.fine_tuned)}
            if rung != "phase":
                policies.update({os.path.basename(path): (kind, path)
                                 for path in args.checkpoints})
            results = compare_policies(policies, config.env_id,
                                       dict(config.env_kwargs, model=rung), n, args.seed,
                                       workers=args.workers, progress=True)
            success[rung] = {name: np.array([o.success for o in out], float)
                             for name, out in results.items()}
            rows[rung] = {}
            for name, out in results.items():
                summary = summarize_outcomes(out)
                summary["success_ci95"] = wilson_interval(int(success[rung][name].sum()), n)
                rows[rung][name] = summary
        for rung in episodes:
            if rung == "phase":
                continue
            pre = success[rung]["pretrained"]
            for name, post in success[rung].items():
                if name == "pretrained":
                    continue
                key = "" if name == "fine-tuned" else f"{name}:"
                rows[rung][f"{key}fine_tuned_minus_pretrained"] = paired_difference(pre, post)
                try:
                    rows[rung][f"{key}gap_recovered"] = recovered_fraction(
                        success["phase"]["pretrained"], pre, post)
                except ValueError as err:       # no gap on this rung in this mode
                    rows[rung][f"{key}gap_recovered"] = str(err)
        report["modes"][mode] = rows
        _print(mode, rows)
    print(json.dumps(strict(report)))


def _print(mode: str, rows: dict) -> None:
    print(f"\nactions: {mode}")
    for rung, row in rows.items():
        for name, summary in row.items():
            if isinstance(summary, dict):
                low, high = summary["success_ci95"]
                print(f"  {rung:9s} {name:24s} success {summary['success_rate']:.2f} "
                      f"[{low:.2f}, {high:.2f}] of {summary['episodes']}")
        for key, value in row.items():
            if key.endswith("fine_tuned_minus_pretrained"):
                d, lo, hi = value
                print(f"  {rung:9s} {key}: {d:+.2f} [{lo:+.2f}, {hi:+.2f}]")
            elif key.endswith("gap_recovered"):
                print(f"  {rung:9s} {key}: " + (value if isinstance(value, str) else
                      f"{value[0]:.2f} [{value[1]:.2f}, {value[2]:.2f}]"))


if __name__ == "__main__":
    main()
