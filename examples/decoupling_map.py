"""The paper's decoupling map at μ = 100: Ĥ, v^h and q over (Sp, μa) on the chemoEH model.

Runs the grid on the sweep machinery (Dask, resumable store), then draws three panels like the
paper's: the decoupling ratio Ĥ = std(N)/std(μγ) (log colour), the head velocity v^h and the
wavenumber q.  Bull-sperm motors (η 0.34, ζ 0.6), 60 τ per run, 51 points.
Usage: python examples/decoupling_map.py [--out DIR] [--workers N]
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flagella_gym.sweeps import SweepSpec, SweepStore, run_sweep  # noqa: E402

SP = (1.0, 2.0, 3.0, 4.0, 5.0)
MU_A = (1500.0, 2000.0, 2800.0, 4000.0)
SPEC = SweepSpec("chemoeh", 60.0, {"mu": (100.0,), "mu_a": MU_A, "eta": (0.34,),
                                   "zeta": (0.6,), "sp": SP}, points=51)


def _panel(fig, ax, table, column, title, log=False):
    grid = np.full((len(MU_A), len(SP)), np.nan)
    for _, row in table.iterrows():
        if row["status"] == "completed" and column in row:
            grid[MU_A.index(row["mu_a"]), SP.index(row["sp"])] = row[column]
    values = np.log10(np.abs(grid)) if log else grid
    mesh = ax.pcolormesh(SP, MU_A, values, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=("log10 " if log else "") + title)
    ax.set(xlabel="sperm number Sp", ylabel="motor activity μa", title=title)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="examples-output/decoupling-map")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    store = os.path.join(args.out, "sweep")
    run_sweep(SPEC, store, workers=args.workers)
    table = SweepStore(store).summary()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    _panel(fig, axes[0], table, "measures.swimming.decoupling_ratio", "Ĥ", log=True)
    _panel(fig, axes[1], table, "measures.swimming.head_velocity", "v^h (L/τ)")
    _panel(fig, axes[2], table, "measures.swimming.wavenumber", "q")
    png = os.path.join(args.out, "decoupling_map.png")
    fig.savefig(png, dpi=120)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
