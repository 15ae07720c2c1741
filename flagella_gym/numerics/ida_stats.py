"""IDA's own counters (steps, Newton iterations, failures), read through SUNDIALS' C API.

scikits-odes 3.0 keeps the ``void *ida_mem`` of its ``IDA`` object private.  The object's C
layout is fixed by the pinned release (``ida.pxd``), so the pointer is read at its offset
after checking two neighbouring fields whose values are known (the problem size and six
Python lists).  If a check fails -- another scikits-odes build -- statistics are simply not
reported; nothing else depends on this module.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache

__all__ = ["ida_counters"]

# Offsets in bytes into the scikits-odes 3.0.0 ``IDA`` extension type (x86-64 / aarch64).
_OFFSET_N = 88
_OFFSET_LISTS = range(96, 144, 8)
_OFFSET_IDA_MEM = 224

_COUNTERS = {
    "steps": "IDAGetNumSteps",
    "residual_evals": "IDAGetNumResEvals",
    "jacobian_evals": "IDAGetNumJacEvals",
    "newton_iters": "IDAGetNumNonlinSolvIters",
    "newton_conv_fails": "IDAGetNumNonlinSolvConvFails",
    "error_test_fails": "IDAGetNumErrTestFails",
}


@lru_cache(maxsize=1)
def _library() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("sundials_ida")
    for candidate in filter(None, [name, "libsundials_ida.so.6", "libsundials_ida.so"]):
        try:
            return ctypes.CDLL(candidate)
        except OSError:
            continue
    return None


def _ida_mem(ida: object, size: int) -> int | None:
    """The IDA memory pointer of a scikits-odes ``IDA`` object, or None if unverifiable."""
    base = id(ida)
    if ctypes.c_long.from_address(base + _OFFSET_N).value != size:
        return None
    for offset in _OFFSET_LISTS:
        ptr = ctypes.c_void_p.from_address(base + offset).value
        if not ptr or type(ctypes.cast(ptr, ctypes.py_object).value) is not list:
            return None
    return ctypes.c_void_p.from_address(base + _OFFSET_IDA_MEM).value


def ida_counters(ida: object, size: int) -> dict[str, int]:
    """IDA's cumulative counters for ``ida`` (problem size ``size``); {} where unavailable."""
    lib = _library()
    mem = _ida_mem(ida, size) if lib is not None else None
    if not mem:
        return {}
    out: dict[str, int] = {}
    for key, fname in _COUNTERS.items():
        value = ctypes.c_long()
        fn = getattr(lib, fname)
        fn.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_long)]
        if fn(mem, ctypes.byref(value)) == 0:
            out[key] = int(value.value)
    return out
