"""Shipped policy vs the scripted curvature controller vs random actions on held-out seeds.

    .venv/bin/python agents/evaluate.py [--episodes 50] [--seed 10000] [--model chemoeh] [--plot eval.png]
"""

import sys

from flagella_gym.cli import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
