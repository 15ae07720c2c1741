"""Interleaved repeats: how the benches hold still on a shared machine.

A ratio of two wall times measured once each moves with whatever else the machine does
between them.  Measured as rounds A, B, C, A, B, C, … instead, every round sees the same
machine for each case; the ratio is taken per round, and the median over rounds is reported
with its spread (max − min), so a reader sees how far one figure can be trusted.

A process's first full-length round still runs on memory and caches it has not touched at
that size (the compile runs before it are short), so benches run ``warmup`` untimed rounds
before the timed ones.
"""

from __future__ import annotations

import statistics
import time
from typing import Callable, Mapping

__all__ = ["interleaved", "median_and_spread", "ratio_stats", "timed"]


def timed(run: Callable[[], object]) -> float:
    """Wall time of one call of ``run``, s."""
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def interleaved(cases: Mapping[str, Callable[[], float]], repeats: int,
                log: Callable[[str], None] = lambda _: None,
                warmup: int = 0) -> dict[str, list[float]]:
    """Each case once per round, ``warmup`` untimed rounds and then ``repeats`` rounds, in the
    given order every round.

    A case is a callable returning its own measurement (a wall time in s, or any cost);
    returns each case's measurements in round order (lists of length ``repeats``; the warm-up
    rounds' are dropped)."""
    if repeats < 1:
        raise ValueError(f"repeats must be an integer in [1, inf), got {repeats}")
    if warmup < 0:
        raise ValueError(f"warmup must be an integer in [0, inf), got {warmup}")
    for k in range(warmup):
        for case in cases.values():
            case()
        log(f"warm-up round {k + 1}/{warmup} done (not timed)")
    out: dict[str, list[float]] = {name: [] for name in cases}
    for k in range(repeats):
        for name, case in cases.items():
            out[name].append(case())
        log(f"round {k + 1}/{repeats}: " + ", ".join(f"{n} {v[-1]:.3g}" for n, v in out.items()))
    return out


def median_and_spread(values: list[float]) -> tuple[float, float]:
    """(median, max − min) of ``values``."""
    return statistics.median(values), max(values) - min(values)


def ratio_stats(numerator: list[float], denominator: list[float]) -> tuple[float, float]:
    """(median, max − min) of the per-round ratios numerator[k] / denominator[k]."""
    return median_and_spread([a / b for a, b in zip(numerator, denominator)])
