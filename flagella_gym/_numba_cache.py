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

__all__ = ["configure"]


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
