"""Old module paths of moved modules, kept importable.

Modules that moved to the package that owns them (the layout in README.md) are still found
under the path they had: ``import flagella_gym.results`` gives the module object of
``flagella_gym.simulation.results``, so old imports and old pickles keep working without a
stub file per old path.  New code imports the new path.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
from types import ModuleType

__all__ = ["MOVED", "install"]

#: old dotted path -> the module now holding its contents
MOVED = {
    "flagella_gym.results": "flagella_gym.simulation.results",
    "flagella_gym.simulation_batch": "flagella_gym.simulation.batch",
    "flagella_gym.control_ramp": "flagella_gym.simulation.control_ramp",
    "flagella_gym.envs.limit_cycle": "flagella_gym.simulation.limit_cycle",
    "flagella_gym.sweep_grid": "flagella_gym.sweeps.grid",
    "flagella_gym.plotting": "flagella_gym.figures.beats",
    "flagella_gym.agents.plots": "flagella_gym.figures.policy_comparison",
    "flagella_gym.analysis.fit_figures": "flagella_gym.figures.fits",
    "flagella_gym.envs.render": "flagella_gym.figures.env_frame",
    "flagella_gym.analysis.fitting": "flagella_gym.fitting.sweep_fit",
    "flagella_gym.analysis.batch_fit": "flagella_gym.fitting.cells",
    "flagella_gym.analysis.linear_response": "flagella_gym.fitting.linear_response",
    "flagella_gym.analysis.wellposedness": "flagella_gym.bench.wellposedness",
    "flagella_gym.envs.rungs": "flagella_gym.rungs",
    "flagella_gym.envs.spans": "flagella_gym.rungs.spans",
    "flagella_gym.phase.rung": "flagella_gym.rungs.phase",
    "flagella_gym.phase.vector_env": "flagella_gym.envs.phase_vector",
    "flagella_gym.phase.fidelity": "flagella_gym.phase.fidelity_cases",
    "flagella_gym.phase.tables": "flagella_gym.phase",
    "flagella_gym.physics.rd": "flagella_gym.physics.rd_dae",
    "flagella_gym.physics.chemoeh": "flagella_gym.physics.chemoeh_dae",
    "flagella_gym.physics.decoupled": "flagella_gym.physics.rigid_body",
    "flagella_gym.recording.result": "flagella_gym.recording.simulation_result",
}


class _Alias(importlib.abc.Loader):
    """Loads an old path as the module at its new path (the same object)."""

    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return importlib.import_module(self.target)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the module was executed under its new name."""


class _MovedFinder(importlib.abc.MetaPathFinder):
    """Finds the old paths of :data:`MOVED` (and only those)."""

    def find_spec(self, fullname: str, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install() -> None:
    """Make the old paths importable (once per process)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
