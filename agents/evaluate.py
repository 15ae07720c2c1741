"""A policy (default: the shipped one) against the scripted curvature controller and random
actions on the same held-out seeds, on the rung you ask for.

    .venv/bin/python agents/evaluate.py [--policy runs/<name>/model.zip] [--episodes 50] [--seed 10000] [--model chemoeh] [--plot eval.png]

The same as ``flagella-gym evaluate``: a table, and its JSON as the last stdout line.
"""

import sys

from flagella_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
