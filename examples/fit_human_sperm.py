"""Fit the RD model to the 3D human sperm beat of ../shared/data (polymaths lab, CC0).

The head-fixed, spline-smoothed centrelines of cell Sp_8 (cell index 7, 90 frames/s) are
projected onto their beat plane, turned into tangent angles ψ(s, t), and their fundamental
mode is compared with an RD sweep at μ = 100 (modes only, 51 points, 100 τ); the best grid
point is then refined with Nelder–Mead over (μa, η, ζ).  The sweep store is resumable.

Usage: python examples/fit_human_sperm.py [DATA.mat] [--out DIR] [--workers N] [--quick]
The data are read from their path and never copied into the repository.
"""

import argparse
import math
import os

import numpy as np

from flagella_gym.fitting.sweep_fit import fit
from flagella_gym.analysis.waveforms import load_mode
from flagella_gym.figures.fits import plot_fit
from flagella_gym.sweeps import SweepSpec, SweepStore, run_sweep

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "shared", "data", "human-sperm-3d-polymaths",
                    "03_Head_Fixed_Frame_Method_Rotations_Traces_raw_5_Microns_Difraction_"
                    "head_spin_rxmSSppxyz.mat")

GRID = SweepSpec("rd", 100.0, {
    "mu": (100.0,),
    "mu_a": tuple(float(a) for a in np.arange(1000.0, 17001.0, 2000.0)),
    "eta": tuple(float(e) for e in np.round(np.arange(0.02, 0.51, 0.08), 4)),
    "zeta": (0.1, 0.4, 0.7, 1.0)}, points=51)
# --quick: a 3 × 3 × 2 grid of 60 τ runs, to try the pipeline in about a minute.
QUICK = SweepSpec("rd", 60.0, {"mu": (100.0,), "mu_a": (3000.0, 7000.0, 11000.0),
                               "eta": (0.1, 0.26, 0.42), "zeta": (0.4, 1.0)}, points=51)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", nargs="?", default=DATA)
    parser.add_argument("--out", default="examples-output/human-sperm")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--max-evaluations", type=int, default=30)
    parser.add_argument("--quick", action="store_true", help="small grid, few refinements")
    args = parser.parse_args()
    data = load_mode(args.data, cell=7, fps=90.0)
    print(f"data: beat frequency {data.omega / 2 / math.pi:.2f} Hz")
    store = os.path.join(args.out, "sweep-quick" if args.quick else "sweep")
    run_sweep(QUICK if args.quick else GRID, store, workers=args.workers)
    result = fit(data, SweepStore(store), refine_fit=True,
                 max_evaluations=4 if args.quick else args.max_evaluations)
    print(f"best: {result.params}, R² = {result.r2:.3f}, ε = {result.epsilon:.2f}, "
          f"τ = {result.tau_seconds * 1e3:.1f} ms (grid best R² {result.grid_best['r2']:.3f})")
    png = os.path.join(args.out, "fit_human_sperm.png")
    title = ", ".join(f"{k} = {v:.4g}" for k, v in result.params.items())
    plot_fit(data.on(result.s), result.s, result.model_mode, png,
             title=f"human sperm (Sp_8) vs RD: {title}; R² = {result.r2:.3f}")
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
