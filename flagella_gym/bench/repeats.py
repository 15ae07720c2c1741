"""Interleaved repeats: how the benches hold still on a shared machine.

A ratio of two wall times measured once each moves with whatever else the machine does
between them.  Measured as rounds A, B, C, A, B, C, … instead, every round sees the same
machine for each case; the ratio is taken per round, and the median over rounds is reported
with its spread (max − min), so a reader sees how far one figure can be trusted.

Drift also moves a ratio within a round: RD's 60 τ and chemoEH's run one after the other, tens
of seconds apart, and one machine's speed changed by half between two such runs.  So a round
can run its cases in slices instead (:func:`interleaved_slices`: A₁ B₁ C₁ A₂ B₂ C₂ … until
every case has finished): each case's measurement is the sum of its slices, and the cases share
whatever the machine did during the round.

A process's first full-length round still runs on memory and caches it has not touched at
that size (the compile runs before it are short), so benches run ``warmup`` untimed rounds
before the timed ones.
"""

from __future__ import annotations

import statistics
import time
from typing import Callable, Iterator, Mapping

__all__ = ["interleaved", "interleaved_slices", "median_and_spread", "ratio_stats", "timed"]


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
    return _rounds(lambda: {name: case() for name, case in cases.items()}, tuple(cases),
                   repeats, log, warmup)


def _rounds(run_round: Callable[[], dict[str, float]], names: tuple[str, ...], repeats: int,
            log: Callable[[str], None], warmup: int) -> dict[str, list[float]]:
    """``warmup`` untimed calls of ``run_round``, then ``repeats`` timed ones; each case's
    measurements in round order."""
    if repeats < 1:
        raise ValueError(f"repeats must be an integer in [1, inf), got {repeats}")
    if warmup < 0:
        raise ValueError(f"warmup must be an integer in [0, inf), got {warmup}")
    for k in range(warmup):
        run_round()
        log(f"warm-up round {k + 1}/{warmup} done (not timed)")
    out: dict[str, list[float]] = {name: [] for name in names}
    for k in range(repeats):
        for name, value in run_round().items():
            out[name].append(value)
        log(f"round {k + 1}/{repeats}: " + ", ".join(f"{n} {v[-1]:.3g}" for n, v in out.items()))
    return out


def _sliced_round(cases: Mapping[str, Callable[[], Iterator[float]]]) -> dict[str, float]:
    """One round of :func:`interleaved_slices`: every case's slices in turn; their sums."""
    runs = {name: iter(case()) for name, case in cases.items()}
    totals = dict.fromkeys(cases, 0.0)
    while runs:
        for name in list(runs):
            try:
                totals[name] += next(runs[name])
            except StopIteration:
                del runs[name]
    return totals


def interleaved_slices(cases: Mapping[str, Callable[[], Iterator[float]]], repeats: int,
                       log: Callable[[str], None] = lambda _: None,
                       warmup: int = 0) -> dict[str, list[float]]:
    """As :func:`interleaved`, with every round's cases run in slices, in turn.

    A case is a callable that starts one run and returns an iterator over its slices, each
    yielding the slice's measurement (a wall time in s); a case's measurement in a round is the
    sum over its slices.  Returns each case's sums in round order (lists of length
    ``repeats``; the ``warmup`` rounds' are dropped)."""
    return _rounds(lambda: _sliced_round(cases), tuple(cases), repeats, log, warmup)


def median_and_spread(values: list[float]) -> tuple[float, float]:
    """(median, max − min) of ``values``."""
    return statistics.median(values), max(values) - min(values)


def ratio_stats(numerator: list[float], denominator: list[float]) -> tuple[float, float]:
    """(median, max − min) of the per-round ratios numerator[k] / denominator[k]."""
    return median_and_spread([a / b for a, b in zip(numerator, denominator)])
