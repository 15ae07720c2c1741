"""Figure of a policy comparison: success rate, time to source and final distance."""

from __future__ import annotations

import os
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..agents.evaluation import EpisodeOutcome  # noqa: E402

__all__ = ["plot_evaluation"]


def plot_evaluation(results: dict[str, Sequence[EpisodeOutcome]], path: str,
                    title: str = "") -> None:
    """Three panels per policy: success rate (bars), time to source and final distance (dots
    per episode)."""
    names = list(results)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    colours = [f"C{k}" for k in range(len(names))]  # one colour per policy in every panel
    rates = [np.mean([o.success for o in results[n]]) for n in names]
    axes[0].bar(names, rates, color=colours)
    axes[0].set(ylim=(0, 1), ylabel="success rate", title="reached the source")
    for k, n in enumerate(names):
        times = [o.time for o in results[n] if o.success]
        final = [o.final_distance for o in results[n]]
        jitter = np.linspace(-0.15, 0.15, max(len(final), 1))
        axes[1].scatter(k + jitter[:len(times)], times, s=10, color=colours[k])
        axes[2].scatter(k + jitter, final, s=10, color=colours[k])
    axes[1].set(xticks=range(len(names)), xticklabels=names, ylabel="time to source (τ)",
                title="successful episodes")
    axes[2].set(xticks=range(len(names)), xticklabels=names, ylabel="final distance (L)",
                title="all episodes")
    fig.suptitle(title)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
