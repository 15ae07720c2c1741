"""Benchmark of the paper's comparison: RD vs linear sliding and curvature control (Fig. 7).

Builds (or resumes) two small RD sweep stores, μ = 10 and μ = 100 (coarse grids, 51 points,
300 τ so that the analysed second half holds > 20 periods at all but the slowest grid points),
writes model-generated noisy cells (the paper's three fitted sets and three more, off the
grids), then times one ``flagella-gym compare`` command on those cells plus the human-sperm beat
of ../shared/data (cell Sp_8 of the smoothed and of the raw head-fixed traces, 90 frames/s).
The data are read from their path and never copied.  Target: the comparison in ≤ 5 min given
the stores.

Usage: python examples/compare_linear_models.py [--out DIR] [--workers N]
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from flagella_gym.parameters import MotorParams
from flagella_gym.simulation import SolverOptions, simulate_rd
from flagella_gym.sweeps import SweepSpec, run_sweep

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "..", "shared", "data", "human-sperm-3d-polymaths")
HUMAN = [os.path.join(DATA, "03_Head_Fixed_Frame_Method_Rotations_Traces_raw_5_Microns_"
                      "Difraction_head_spin_" + kind + ".mat")
         for kind in ("rxmSSppxyz", "rxmHeadNBT")]
STORES = {
    "mu10": SweepSpec("rd", 300.0, {"mu": (10.0,), "mu_a": (500.0, 1000.0, 1600.0, 2200.0),
                                    "eta": (0.1, 0.2, 0.3), "zeta": (0.6, 1.0)}, points=51),
    "mu100": SweepSpec("rd", 300.0, {"mu": (100.0,), "mu_a": (2000.0, 5000.0, 8000.0, 11000.0),
                                     "eta": (0.1, 0.26, 0.42), "zeta": (0.4, 1.0)}, points=51),
}
# (name, μ, μa, η, ζ): the paper's fitted sets (docs/model.md) and three others.
CELLS = [("wild-type", 10.0, 1570.0, 0.096, 0.96), ("mbo2", 10.0, 490.0, 0.332, 0.88),
         ("bull-sperm", 100.0, 2000.0, 0.34, 0.6), ("mu10-b", 10.0, 1200.0, 0.25, 0.7),
         ("mu100-b", 100.0, 6000.0, 0.2, 0.8), ("mu100-c", 100.0, 9000.0, 0.4, 0.5)]


def model_cells(folder: str, t_end: float = 150.0, noise: float = 0.05) -> list[str]:
    """Noisy RD waveforms (NPZ psi + dt, time in τ; the second half of ``t_end``) at CELLS,
    written once; returns their paths."""
    os.makedirs(folder, exist_ok=True)
    rng = np.random.default_rng(0)
    paths = []
    for name, mu, mu_a, eta, zeta in CELLS:
        path = os.path.join(folder, f"{name}.npz")
        if not os.path.exists(path):
            ds = simulate_rd(MotorParams(mu=mu, mu_a=mu_a, eta=eta, zeta=zeta), t_end,
                             options=SolverOptions(points=101), save_every=0.02)
            psi = ds["gamma"].values[ds.sizes["time"] // 2:]
            np.savez(path, psi=psi + rng.normal(0.0, noise, psi.shape), dt=0.02)
        paths.append(path)
    return paths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="examples-output/compare-linear")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    stores = []
    for name, spec in STORES.items():
        path = os.path.join(args.out, "sweep-" + name)
        start = time.perf_counter()
        report = run_sweep(spec, path, workers=args.workers, progress=False)
        print(f"store {name}: {report['completed']}/{report['runs']} beat "
              f"({report['computed']} computed in {time.perf_counter() - start:.0f} s)")
        stores += ["--sweep", path]
    cells = model_cells(os.path.join(args.out, "model-cells"))
    human = [p for p in HUMAN if os.path.exists(p)]
    command = [sys.executable, "-m", "flagella_gym.cli", "compare", *cells, *human, *stores,
               "--cell", "7", "--fps", "90", "--csv", os.path.join(args.out, "compare.csv"),
               "--plot", os.path.join(args.out, "compare.png")]
    print("timed:", " ".join(os.path.relpath(c) if os.path.exists(c) else c for c in command))
    start = time.perf_counter()
    out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    elapsed = time.perf_counter() - start
    print("\n".join(out.strip().splitlines()[-(len(cells) + len(human) + 7):-1]))
    table = json.loads(out.strip().splitlines()[-1])
    print(f"comparison of {len(cells)} model cells + {len(human)} human-sperm traces: "
          f"{elapsed:.1f} s wall (target ≤ 300 s), {table['wall_time_s']:.1f} s fitting")


if __name__ == "__main__":
    main()
