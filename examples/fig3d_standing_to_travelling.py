"""Paper Fig. 3d: RD kymographs of γ from a standing wave near onset to base-to-tip travel.

(μ, η, ζ) = (100, 0.14, 0.3) at ε = 0.1, 0.5 and 2 (μa = (1 + ε) μa_crit); the last 5 beats.
Usage: python examples/fig3d_standing_to_travelling.py [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flagella_gym.analysis import summarize  # noqa: E402
from flagella_gym.parameters import MotorParams  # noqa: E402
from flagella_gym.physics.stability import activity_for_epsilon  # noqa: E402
from flagella_gym.simulation import simulate_rd  # noqa: E402


def main(out: str = "fig3d.png") -> None:
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    for ax, eps in zip(axes, (0.1, 0.5, 2.0)):
        params = MotorParams(mu=100.0, mu_a=activity_for_epsilon(eps, 100.0, 0.14, 0.3),
                             eta=0.14, zeta=0.3)
        ds = simulate_rd(params, 80.0)
        summary = summarize(ds)
        recent = ds["gamma"].sel(time=slice(80.0 - 5 * summary["period"], None))
        vmax = float(abs(recent).max())
        ax.pcolormesh(recent["time"], recent["s"], recent.T, cmap="RdBu_r", vmin=-vmax,
                      vmax=vmax, shading="auto", rasterized=True)
        ax.set(title=f"ε = {eps:g}: {summary['wave_direction'].replace('_', ' ')}",
               xlabel="time (τ)", ylabel="s (L)")
    fig.suptitle("RD model, shear angle γ: standing near onset, travelling base to tip far from it")
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
