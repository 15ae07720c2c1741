"""Statistics for judging a rung by the controllers it ranks: confidence intervals of a
controller's success rate and mean return, and how two rungs agree on a panel of controllers.

A fast rung is worth training and comparing controllers on only if it orders them as the
mechanics does.  Three numbers say how well (:func:`compare_rungs`), each computed on the same
controllers run on paired seeds:

* ``srcc``: Spearman's rank correlation of the controllers' mean returns on the two rungs
  (1: the same order; ties get average ranks, as :func:`scipy.stats.spearmanr` gives them);
* ``mmrv``: the mean maximum rank violation of SIMPLER (Li et al. 2024, "Evaluating real-world
  robot manipulation policies in simulation"), on success rates: for each controller i, the
  largest reference-rung success gap |R_i − R_j| over the controllers j the tested rung orders
  the other way round, (S_i < S_j) ≠ (R_i < R_j); averaged over i.  0 when no pair is
  swapped; a swap of two controllers the reference can barely tell apart costs little;
* ``max_success_gap``: the largest |S_i − R_i| over the controllers.

The numbers each report holds are in docs/policy-fidelity.md.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["wilson_interval", "mean_interval", "paired_difference", "recovered_fraction",
           "srcc", "mmrv", "compare_rungs"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % (z = 1.96) Wilson score interval of a success rate successes / n: never
    outside [0, 1], and not of zero width at 0 or n successes (where the normal
    approximation's is)."""
    if not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be an integer in [1, inf), got {n!r}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be an integer in [0, n={n}], got {successes!r}")
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def mean_interval(values: Sequence[float], resamples: int = 10_000,
                  seed: int = 0) -> tuple[float, float]:
    """A 95 % percentile-bootstrap interval of the mean of ``values`` (n,), from its own
    seeded generator (the same values give the same interval)."""
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size < 1:
        raise ValueError(f"values must be a non-empty 1-d sequence, got shape {x.shape}")
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, (resamples, x.size))].mean(axis=1)
    return float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def paired_difference(a: Sequence[float], b: Sequence[float], resamples: int = 10_000,
                      seed: int = 0) -> tuple[float, float, float]:
    """Mean of b − a over paired episodes (same seeds) and its 95 % bootstrap interval."""
    d = np.asarray(b, float) - np.asarray(a, float)
    low, high = mean_interval(d, resamples, seed)
    return float(d.mean()), low, high


def recovered_fraction(source: Sequence[float], before: Sequence[float],
                       after: Sequence[float], resamples: int = 10_000,
                       seed: int = 0) -> tuple[float, float, float]:
    """The share of a transfer gap that fine-tuning recovers, and its 95 % bootstrap interval.

    ``source`` (m,): the pretrained policy's outcomes on the rung it was trained on;
    ``before`` (n,) and ``after`` (n,): the pretrained and the fine-tuned policy on the target
    rung, paired by seed.  The share is (mean(after) − mean(before)) / (mean(source) −
    mean(before)): 1 when fine-tuning brings the target rung up to the source rung's level.
    The target's seed pairs are resampled as pairs; the source episodes independently of
    them, even where they share seeds (which widens the interval, if anything).  Resamples
    whose gap is not positive have no share and are dropped; a ValueError if more than 5 %
    of them are (the gap is not resolved).
    """
    if not isinstance(resamples, int) or resamples < 1:
        raise ValueError(f"resamples must be an integer in [1, inf), got {resamples!r}")
    src = np.asarray(source, float)
    pre, post = np.asarray(before, float), np.asarray(after, float)
    if pre.shape != post.shape or pre.ndim != 1 or pre.size < 1 or src.ndim != 1 \
            or src.size < 1:
        raise ValueError("source must be a non-empty 1-d sequence and before, after paired "
                         f"1-d sequences of one length, got shapes {src.shape}, {pre.shape}, "
                         f"{post.shape}")
    gap = src.mean() - pre.mean()
    if gap <= 0:
        raise ValueError(f"source: the pretrained policy does no better on its own rung "
                         f"({src.mean():.3f}) than on the target ({pre.mean():.3f}): no gap")
    rng = np.random.default_rng(seed)
    s_means = src[rng.integers(0, src.size, (resamples, src.size))].mean(axis=1)
    pick = rng.integers(0, pre.size, (resamples, pre.size))
    pre_means, post_means = pre[pick].mean(axis=1), post[pick].mean(axis=1)
    gaps = s_means - pre_means
    ok = gaps > 0
    if ok.mean() < 0.95:
        raise ValueError(f"source: the gap {gap:.3f} is not resolved: {1 - ok.mean():.0%} of "
                         f"the resamples have none")
    shares = (post_means[ok] - pre_means[ok]) / gaps[ok]
    return (float((post.mean() - pre.mean()) / gap), float(np.quantile(shares, 0.025)),
            float(np.quantile(shares, 0.975)))


def srcc(reference: Sequence[float], tested: Sequence[float]) -> float:
    """Spearman's rank correlation of two scores of the same controllers (n ≥ 2); NaN when
    either is constant (no order to compare)."""
    from scipy.stats import spearmanr
    r, t = _pair(reference, tested)
    if np.ptp(r) == 0 or np.ptp(t) == 0:
        return float("nan")
    return float(spearmanr(r, t).statistic)


def mmrv(reference: Sequence[float], tested: Sequence[float]) -> float:
    """SIMPLER's mean maximum rank violation of the tested rung's scores against the
    reference rung's (module docstring), in the reference's units (success rate: 0 … 1)."""
    r, t = _pair(reference, tested)
    swapped = (t[:, None] < t[None, :]) != (r[:, None] < r[None, :])
    violation = np.abs(r[:, None] - r[None, :]) * swapped
    return float(violation.max(axis=1).mean())


def compare_rungs(reference: dict[str, dict], tested: dict[str, dict]) -> dict[str, float]:
    """How ``tested`` ranks the controllers against ``reference``: ``srcc`` (mean returns),
    ``mmrv`` (success rates), ``max_success_gap`` and the controller it belongs to
    (``max_gap_controller``), over the controllers both hold.  Each argument maps a
    controller's name to its summary (``success_rate``, ``mean_return``)."""
    names = [n for n in reference if n in tested]
    if len(names) < 2:
        raise ValueError(f"controllers: need at least 2 on both rungs, got {names}")
    r_success = [reference[n]["success_rate"] for n in names]
    t_success = [tested[n]["success_rate"] for n in names]
    gaps = np.abs(np.subtract(t_success, r_success))
    return {"srcc": srcc([reference[n]["mean_return"] for n in names],
                         [tested[n]["mean_return"] for n in names]),
            "mmrv": mmrv(r_success, t_success),
            "max_success_gap": float(gaps.max()),
            "max_gap_controller": names[int(gaps.argmax())],
            "controllers": len(names)}


def _pair(reference: Sequence[float], tested: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    r, t = np.asarray(reference, float), np.asarray(tested, float)
    if r.shape != t.shape or r.ndim != 1 or r.size < 2:
        raise ValueError(f"reference and tested must be 1-d of the same length ≥ 2, got "
                         f"shapes {r.shape} and {t.shape}")
    return r, t
