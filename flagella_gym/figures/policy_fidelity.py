"""Figure of a policy-fidelity report (:mod:`flagella_gym.agents.fidelity_report`): per pair
of rungs, each controller's success on the tested rung against the reference rung on the
pair's shared seeds (95 % intervals, the ±0.10 band of the target), and its mean return
likewise."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_fidelity"]


def plot_fidelity(report: dict, path: str) -> None:
    """Two panels per pair ("A:B"): success rate and mean return of every controller, B on x,
    A on y; points on the diagonal are controllers the two rungs agree on."""
    pairs = list(report["pairs"])
    if not pairs:
        return
    names = list(report["controllers"])
    fig, axes = plt.subplots(len(pairs), 2, figsize=(10, 4.4 * len(pairs)), squeeze=False,
                             constrained_layout=True)
    gap = report["targets"]["max_success_gap"]
    for row, key in enumerate(pairs):
        tested, reference = key.split(":")
        p = report["pairs"][key]
        for col, (value, ci, label) in enumerate((("success_rate", "success_ci", "success"),
                                                  ("mean_return", "return_ci", "mean return"))):
            ax = axes[row, col]
            # the controllers on the pair's shared seeds, as its SRCC and MMRV saw them
            figures = p.get("paired", report["controllers"])
            for k, name in enumerate(names):
                x, y = (figures[name][r] for r in (reference, tested))
                ax.errorbar(x[value], y[value], color=f"C{k % 10}",
                            marker="os^"[k // 10 % 3], label=name,
                            xerr=np.abs(np.subtract(x[ci], x[value]))[:, None],
                            yerr=np.abs(np.subtract(y[ci], y[value]))[:, None])
            low, high = ax.get_xlim()
            line = np.array([min(low, ax.get_ylim()[0]), max(high, ax.get_ylim()[1])])
            ax.plot(line, line, "k-", lw=0.8)
            if col == 0:
                ax.fill_between(line, line - gap, line + gap, color="0.85", zorder=0,
                                label=f"±{gap:.2f}")
                ax.set(xlim=(-0.03, 1.03), ylim=(-0.03, 1.03))
            srcc = "–" if p["srcc"] is None else f"{p['srcc']:.2f}"
            ax.set(xlabel=f"{label} on {reference}", ylabel=f"{label} on {tested}",
                   title=(f"{key}: SRCC {srcc}, MMRV {p['mmrv']:.3f}, "
                          f"largest gap {p['max_success_gap']:.2f}") if col == 0 else
                   f"{key}, {p['seeds']} paired seeds")
        if row == 0:
            axes[row, 1].legend(fontsize=7, loc="best")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
