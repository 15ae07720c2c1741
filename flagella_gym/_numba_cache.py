"""Numba's on-disk cache, keyed by a hash of the package's own sources.

numba invalidates a cached function when its own file changes, but not when a compiled function
it calls from another module changes: after an upgrade or an edit of ``physics/rd_dae.py`` the
cached BDF kernel would keep running the old residual.  A cache directory named after a hash
of every source file of the package makes any change start a fresh cache (and works when the
installed package directory is read-only).  A user's own ``NUMBA_CACHE_DIR`` is respected.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

__all__ = ["configure", "serial_first"]


def _source_hash(root: Path) -> str:
    digest = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def configure() -> None:
    """Point numba's cache at ``$XDG_CACHE_HOME/flagella-gym/numba-<hash>`` (once per process,
    before any of the package's compiled functions are defined)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    cache = base / "flagella-gym" / f"numba-{_source_hash(Path(__file__).parent)}"
    os.environ["NUMBA_CACHE_DIR"] = str(cache)
    if "numba" in sys.modules:          # already imported: its config was read at import
        sys.modules["numba"].config.CACHE_DIR = str(cache)


#: parallel kernels already started in this process (:func:`serial_first`)
_STARTED: set = set()


def serial_first(parallel, serial, args: tuple) -> None:
    """Have ``serial`` compiled (or loaded) for the types of ``args`` before ``parallel``, its
    parallel twin, first runs in this process.

    numba's parfor array analysis fails ("Dimension mismatch") on inlined helpers such as the
    phase rung's weight tuples when a parallel kernel is the first to compile them: a fresh
    cache and ``gym.make_vec(..., num_envs=1024, model="phase")`` as a process's first call.
    Compiled after the serial twin, it compiles; with a warm cache both only load.  After the
    first call the check is skipped: asking numba for a kernel's signatures costs about 50 µs,
    a step's worth at 1024 envs.
    """
    if parallel in _STARTED:
        return
    if not parallel.signatures:
        import numba   # here: configure() must run before numba is first imported
        serial.compile(tuple(numba.typeof(a) for a in args))
    _STARTED.add(parallel)
