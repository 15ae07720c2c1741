"""The paper's Fig. 5b at μ = 100: Ĥ, v^h and q over (Sp, μa) on the chemoEH model.

Runs the grid on the sweep machinery (Dask, resumable store), then draws three panels like the
paper's: the decoupling ratio Ĥ = std(N)/std(μγ) (log colour, with the 5 % line that bounds the
decoupling region), the head velocity v^h and the wavenumber q; the paper's three
moment-balance cases (μa 2800, Sp 1, 3, 5) are marked.  Bull-sperm motors (η 0.34, ζ 0.6),
60 τ per run, 101 points (at 51, v^h at μa 2800 comes out 8 % low).  The shipped figure is
docs/decoupling-map.png; docs/model.md §5.3 says what it shows.
Usage: python examples/decoupling_map.py [--out DIR] [--png PATH] [--workers N]
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flagella_gym.rungs.spans import DECOUPLING_LIMIT  # noqa: E402
from flagella_gym.sweeps import SweepSpec, SweepStore, run_sweep  # noqa: E402

SP = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
MU_A = (1500.0, 2000.0, 2800.0, 4000.0, 6000.0)
SPEC = SweepSpec("chemoeh", 60.0, {"mu": (100.0,), "mu_a": MU_A, "eta": (0.34,),
                                   "zeta": (0.6,), "sp": SP}, points=101)
#: the paper's Fig. 5a cases: inside, on and outside the 5 % line
PAPER_CASES = ((1.0, 2800.0), (3.0, 2800.0), (5.0, 2800.0))


def _grid(table, column: str) -> np.ndarray:
    """(len(MU_A), len(SP)) values of ``column``, NaN where a run did not complete."""
    grid = np.full((len(MU_A), len(SP)), np.nan)
    for _, row in table.iterrows():
        if row["status"] == "completed" and column in row:
            grid[MU_A.index(row["mu_a"]), SP.index(row["sp"])] = row[column]
    return grid


def _panel(fig, ax, grid, title, h_grid, label, log=False):
    values = np.log10(np.abs(grid)) if log else grid
    mesh = ax.pcolormesh(SP, MU_A, values, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=label)
    ax.contour(SP, MU_A, np.log10(h_grid), levels=[np.log10(DECOUPLING_LIMIT)],
               colors="w", linestyles="--")
    for sp, mu_a in PAPER_CASES:
        ax.plot(sp, mu_a, "^", color="tab:red", markeredgecolor="k")
    ax.set(xlabel="sperm number Sp", ylabel="motor activity μa", title=title)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="examples-output/decoupling-map")
    parser.add_argument("--png", default=None, help="the figure (default OUT/decoupling_map.png)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    store = os.path.join(args.out, "sweep")
    run_sweep(SPEC, store, workers=args.workers)
    table = SweepStore(store).summary()
    h = _grid(table, "measures.swimming.decoupling_ratio")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    _panel(fig, axes[0], h, "Ĥ (dashed: 5 %, the decoupling region to its left)", h,
           "log10 Ĥ", log=True)
    _panel(fig, axes[1], _grid(table, "measures.swimming.head_velocity"), "head velocity v^h",
           h, "v^h (L/τ)")
    _panel(fig, axes[2], _grid(table, "measures.swimming.wavenumber"), "wavenumber q", h, "q")
    png = args.png or os.path.join(args.out, "decoupling_map.png")
    fig.savefig(png, dpi=110)
    print(f"wrote {png}")
    for i, mu_a in enumerate(MU_A):
        inside = [sp for sp, value in zip(SP, h[i]) if value < DECOUPLING_LIMIT]
        print(f"μa {mu_a:g}: Ĥ < 5 % up to Sp {max(inside) if inside else float('nan'):g}")


if __name__ == "__main__":
    main()
