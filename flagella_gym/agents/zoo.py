"""rl-zoo3's scripts with flagella-gym's env ids registered.

``rl_zoo3.train`` and ``rl_zoo3.enjoy`` take ``--gym-packages flagella_gym`` and need nothing
from here.  ``rl_zoo3.record_video`` (and ``record_training``) have no such option, and
Gymnasium has no plugin entry points, so they cannot see ``flagella_gym/…`` ids on their own::

    python -m flagella_gym.agents.zoo record_video --algo ppo --env flagella_gym/Chemotaxis-v0 \\
        -f logs --exp-id 1 -n 200

runs rl-zoo3's ``record_video`` (any ``rl_zoo3.<script>``) after ``import flagella_gym``.
"""

from __future__ import annotations

import runpy
import sys

#: the rl-zoo3 scripts this runs
SCRIPTS = ("train", "enjoy", "record_video", "record_training", "benchmark")


def main(argv: list[str] | None = None) -> None:
    """``argv[0]`` is the rl-zoo3 script, the rest its own arguments."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in SCRIPTS:
        raise SystemExit(f"usage: python -m flagella_gym.agents.zoo {{{','.join(SCRIPTS)}}} "
                         "[rl-zoo3 arguments]")
    import flagella_gym  # noqa: F401  (registers the flagella_gym/… env ids)
    script = argv.pop(0)
    sys.argv = [f"rl_zoo3.{script}", *argv]
    runpy.run_module(f"rl_zoo3.{script}", run_name="__main__", alter_sys=True)


if __name__ == "__main__":
    main()
