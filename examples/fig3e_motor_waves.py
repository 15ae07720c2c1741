"""Paper Fig. 3e: the motor waves behind a travelling beat -- kymographs of n⁺ and n⁻ with γ.

(μ, η, ζ) = (100, 0.14, 0.3) at ε = 2 (μa = 3 μa_crit); the last 4 beats of 80 τ.  The bound
fractions travel base to tip with the shear wave, n⁺ and n⁻ half a period apart (tug-of-war).
Usage: python examples/fig3e_motor_waves.py [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from flagella_gym.analysis import summarize  # noqa: E402
from flagella_gym.parameters import MotorParams  # noqa: E402
from flagella_gym.physics.stability import activity_for_epsilon  # noqa: E402
from flagella_gym.simulation import simulate_rd  # noqa: E402


def main(out: str = "fig3e.png") -> None:
    params = MotorParams(mu=100.0, mu_a=activity_for_epsilon(2.0, 100.0, 0.14, 0.3),
                         eta=0.14, zeta=0.3)
    ds = simulate_rd(params, 80.0)
    period = summarize(ds)["period"]
    recent = ds.sel(time=slice(80.0 - 4 * period, None))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    for ax, (name, title, cmap) in zip(axes, (("gamma", "shear angle γ", "RdBu_r"),
                                              ("n_plus", "bound fraction n⁺", "Greens"),
                                              ("n_minus", "bound fraction n⁻", "Blues"))):
        da = recent[name]
        mesh = ax.pcolormesh(da["time"], da["s"], da.T, cmap=cmap, shading="auto",
                             rasterized=True)
        fig.colorbar(mesh, ax=ax)
        ax.set(xlabel="time (τ)", ylabel="arclength s (L)", title=title)
    fig.suptitle(f"motor waves, μ = 100, η = 0.14, ζ = 0.3, ε = 2 (period {period:.2f} τ)")
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
