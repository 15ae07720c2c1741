"""The well-posedness map drawn (docs/wellposedness.png): cost per τ over the constant
controls, failures, runs without a beat and chemoEH runs outside the decoupling region
marked."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["plot_map", "COLUMNS"]

#: panels per row
COLUMNS = 5


def plot_map(data: dict, path: str) -> None:
    """One panel per model (and Sp) of a :func:`~flagella_gym.bench.wellposedness.build_map`
    map, :data:`COLUMNS` to a row: cost per τ over (μa, C), failures crossed, no beat circled,
    Ĥ above the decoupling limit dotted; write ``path`` (PNG)."""
    from ..rungs.spans import DECOUPLING_LIMIT
    panels = [(m, sp) for m, rows in data["constant"].items()
              for sp in sorted({r["sp"] for r in rows})]
    nrows = -(-len(panels) // COLUMNS)
    ncols = min(COLUMNS, len(panels))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.9 * nrows), squeeze=False,
                             gridspec_kw={"hspace": 0.55})
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    base = data["base"]["mu_a"]
    for k, (ax, (model, sp)) in enumerate(zip(axes.flat, panels)):
        rows = [r for r in data["constant"][model] if r["sp"] == sp]
        mus = sorted({r["mu_a"] for r in rows})
        cs = sorted({r["curvature"] for r in rows})
        cost = np.full((len(cs), len(mus)), np.nan)
        for r in rows:
            cost[cs.index(r["curvature"]), mus.index(r["mu_a"])] = r["cost_s_per_tau"]
        mesh = ax.imshow(np.log10(np.clip(cost, 1e-4, None)), origin="lower", cmap="viridis",
                         aspect="auto", vmin=-2.5, vmax=0.5)
        for r in rows:
            x, y = mus.index(r["mu_a"]), cs.index(r["curvature"])
            if r["status"] != "completed":
                ax.plot(x, y, "rx", markersize=12, markeredgewidth=2)
            elif not r["beats"]:
                ax.plot(x, y, "wo", markersize=6, markerfacecolor="none")
            elif (r.get("decoupling_ratio") or 0.0) > DECOUPLING_LIMIT:
                ax.plot(x, y, "w.", markersize=5)
        ax.set_xticks(range(len(mus)), [f"{m / base:.2g}" for m in mus], rotation=45)
        ax.set_yticks(range(len(cs)), [f"{c:g}" for c in cs])
        ax.set(xlabel="μa / μa,base", title=f"{model}, Sp = {sp:g}")
        if k % ncols == 0:
            ax.set_ylabel("C")
    fig.colorbar(mesh, ax=axes.ravel().tolist(), label="log10 worker s per τ")
    fig.suptitle("constant controls: cost (the first run of each sweep includes compiling); "
                 f"× solver failure, ○ no beat, · Ĥ > {DECOUPLING_LIMIT:.0%} (outside the "
                 "decoupling region)", fontsize=9)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
