"""Saved chemoEH switches of the maxima stress case (tests/data/*.npz), shared by the tests of
the integrator and of ramped switches."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flagella_gym.parameters import SwimmerParams
from flagella_gym.simulation import Snapshot, SolverOptions


def saved_chemoeh_switch(name: str) -> tuple[Snapshot, SwimmerParams]:
    """(the state before the switch as a 51-node chemoEH snapshot, the parameters after it)
    of ``tests/data/NAME.npz`` (keys t, y, yp, pose, before_*, after_*)."""
    data = np.load(Path(__file__).parent / "data" / f"{name}.npz")

    def params(prefix: str) -> SwimmerParams:
        return SwimmerParams(**{k[len(prefix):]: data[k].item() for k in data.files
                                if k.startswith(prefix)})
    snap = Snapshot("chemoeh", params("before_"), SolverOptions(points=51), float(data["t"]),
                    data["y"], data["yp"], data["pose"])
    return snap, params("after_")
