"""``flagella-gym bench cli``: what the command line costs before it does any work.

Fresh processes, as a user's shell starts them, interleaved round by round
(:mod:`.repeats`): ``flagella-gym --help``, ``flagella-gym simulate rd --t-end 0.1 --out
x.nc``, ``python -c "import flagella_gym"``, and two in-run baselines: the bare interpreter
(``python -c pass``) and the floor of any simulation that writes netCDF (``libraries``:
import numba and xarray, write a 3-value Dataset; xarray imports dask.array, which is
installed for the sweeps, at the first Dataset).  One untimed round first fills numba's cache ("a warm cache"), so the
figures are the start-up a user pays on every call, not the one-off compilation.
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
#: interpreter (``python``); "{out}" is replaced by a temporary netCDF path.
COMMANDS: dict[str, tuple[str, list[str]]] = {
    "help": ("cli", ["--help"]),
    "simulate": ("cli", ["simulate", "rd", "--t-end", "0.1", "--out", "{out}"]),
    "import": ("python", ["-c", "import flagella_gym"]),
    "libraries": ("python", ["-c", "import sys, numpy, numba, xarray; xarray.Dataset({'a': "
                             "('x', numpy.zeros(3))}).to_netcdf(sys.argv[1])", "{out}"]),
    "python": ("python", ["-c", "pass"]),
}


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


def _process(kind: str, argv: list[str], out: str) -> Callable[[], float]:
    """A case: run the command in a fresh process (output discarded); its wall time, s.  One
    BLAS/OpenMP thread unless the caller's environment sets another number, as ``./run``
    starts commands."""
    cmd = [*_program(kind), *(a.replace("{out}", out) for a in argv)]
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))

    def run() -> float:
        def call() -> None:
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
        return timed(call)
    return run


def run_cli_bench(repeats: int = 5, log=print) -> dict:
    """Median wall time of each command over ``repeats`` interleaved fresh processes (≥ 3);
    returns the JSON-ready report: ``help_s``, ``simulate_s``, ``import_s``, ``libraries_s``,
    ``python_s``, each with ``*_spread_s`` (max − min), each round's times (``rounds_s``), the
    repeats and the console script timed (``program``)."""
    if repeats < 3:
        raise ValueError(f"repeats must be an integer in [3, inf), got {repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "x.nc")
        cases = {name: _process(kind, argv, out) for name, (kind, argv) in COMMANDS.items()}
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
