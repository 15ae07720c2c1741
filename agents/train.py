"""Reproduce the shipped chemotaxis policy (PPO, decoupled model, 2 workers, < 1 h here).

    .venv/bin/python agents/train.py [--out runs/chemotaxis-ppo] [other `flagella-gym train` options]

Then copy ``runs/chemotaxis-ppo/{model.zip,config.json}`` to
``flagella_gym/agents/policies/chemotaxis-ppo/`` to ship it.  Interrupted runs resume.
"""

import sys

from flagella_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
