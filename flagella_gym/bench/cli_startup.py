"""``flagella-gym bench cli``: what the command line costs before it does any work.

Fresh processes, as a user's shell starts them, interleaved round by round
(:mod:`.repeats`): ``flagella-gym --help``, ``flagella-gym simulate rd --t-end 0.1 --out
x.nc``, ``python -c "import flagella_gym"``, and in-run baselines: the bare interpreter
(``python -c pass``); the first call of a one-line cached numba function (``numba``: numba's
own start-up, which loads its whole numpy implementation and a BLAS check before any cached
kernel runs, the floor of every command that runs a compiled kernel); importing xarray and
building a 3-value Dataset (``dataset``: xarray imports pandas, and dask.array, installed for
the sweeps, at the first Dataset, the floor of every command that returns a result); and
both with a netCDF write (``libraries``).  One untimed round first fills numba's cache ("a
warm cache"), so the figures are the start-up a user pays on every call, not the one-off
compilation.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from typing import Callable

from .repeats import interleaved, median_and_spread, timed

__all__ = ["run_cli_bench", "COMMANDS"]

#: The timed commands: argv of the ``flagella-gym`` console script (``cli``) or of the
#: interpreter (``python``); "{out}" is replaced by a temporary netCDF path, "{numba}" by a
#: script holding :data:`NUMBA_SCRIPT` (numba caches only functions defined in files).
COMMANDS: dict[str, tuple[str, list[str]]] = {
    "help": ("cli", ["--help"]),
    "simulate": ("cli", ["simulate", "rd", "--t-end", "0.1", "--out", "{out}"]),
    "import": ("python", ["-c", "import flagella_gym"]),
    "libraries": ("python", ["-c", "import sys, numpy, numba, xarray; xarray.Dataset({'a': "
                             "('x', numpy.zeros(3))}).to_netcdf(sys.argv[1])", "{out}"]),
    "numba": ("python", ["{numba}"]),
    "dataset": ("python", ["-c", "import numpy, xarray; xarray.Dataset({'a': ('x', "
                           "numpy.zeros(3))})"]),
    "python": ("python", ["-c", "pass"]),
}

#: The ``numba`` baseline: one cached function, called once.
NUMBA_SCRIPT = """import numba, numpy
@numba.njit(cache=True)
def total(x):
    return x.sum()
total(numpy.zeros(3))
"""


def _program(kind: str) -> list[str]:
    """The interpreter, or the ``flagella-gym`` console script: the one installed beside this
    interpreter, else the one on PATH, else ``python -m flagella_gym.cli``."""
    if kind == "python":
        return [sys.executable]
    script = os.path.join(os.path.dirname(sys.executable), "flagella-gym")
    if os.path.exists(script):
        return [script]
    on_path = shutil.which("flagella-gym")
    return [on_path] if on_path else [sys.executable, "-m", "flagella_gym.cli"]


def _process(kind: str, argv: list[str], paths: dict[str, str]) -> Callable[[], float]:
    """A case: run the command in a fresh process (output discarded); its wall time, s.
    ``paths`` fills the placeholders ("out" → "{out}").  One BLAS/OpenMP thread unless the
    caller's environment sets another number, as ``./run`` starts commands."""
    def filled(arg: str) -> str:
        for key, path in paths.items():
            arg = arg.replace("{" + key + "}", path)
        return arg
    cmd = [*_program(kind), *map(filled, argv)]
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))

    def run() -> float:
        def call() -> None:
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
        return timed(call)
    return run


def run_cli_bench(repeats: int = 5, log=print) -> dict:
    """Median wall time of each command over ``repeats`` interleaved fresh processes (≥ 3);
    returns the JSON-ready report: ``help_s``, ``simulate_s``, ``import_s``, ``libraries_s``,
    ``numba_s``, ``dataset_s``, ``python_s``, each with ``*_spread_s`` (max − min), each
    round's times (``rounds_s``), the repeats and the console script timed (``program``)."""
    if repeats < 3:
        raise ValueError(f"repeats must be an integer in [3, inf), got {repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        paths = {"out": os.path.join(tmp, "x.nc"), "numba": os.path.join(tmp, "numba_floor.py")}
        with open(paths["numba"], "w") as script:
            script.write(NUMBA_SCRIPT)
        cases = {name: _process(kind, argv, paths) for name, (kind, argv) in COMMANDS.items()}
        for case in cases.values():      # warm numba's cache and the file system
            case()
        times = interleaved(cases, repeats, log)
    report: dict = {"repeats": repeats, "program": " ".join(_program("cli")),
                    "rounds_s": times}
    for name, values in times.items():
        median, spread = median_and_spread(values)
        report[f"{name}_s"] = median
        report[f"{name}_spread_s"] = spread
    log(", ".join(f"{name} {report[f'{name}_s']:.3f} s" for name in COMMANDS))
    return report
