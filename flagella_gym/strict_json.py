"""JSON without NaN or infinity: every summary the package prints or writes is strict JSON.

A non-finite float (an SRCC of constant scores, a rate with nothing to divide by) becomes
null, so any JSON reader, not only Python's, reads the output.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["strict"]


def strict(value: Any) -> Any:
    """``value`` with every non-finite float, at any depth of dicts and lists, as None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, list):
        return [strict(v) for v in value]
    return value
