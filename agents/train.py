"""Train a policy from a recipe (default: the shipped policy's, ``agents/chemotaxis-ppo.yml``).

    .venv/bin/python agents/train.py [--config agents/<recipe>.yml] [--out runs/<name>] [other `flagella-gym train` options]

The same as ``flagella-gym train``: the run folder gets ``config.json``, checkpoints, a CSV
log and ``model.zip``; an interrupted run resumes.
"""

import sys

from flagella_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
