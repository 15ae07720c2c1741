"""Paper Fig. 6a: the bull-sperm swimmer (chemoEH, fitted motor set, Sp = 1) in the lab frame.

Head trajectory over the last beats and the flagellum at a few instants; prints v^h and the
distance per beat.  Usage: python examples/fig6_bull_sperm_trajectory.py [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from flagella_gym.analysis.swimming import head_centre, swimming_measures  # noqa: E402
from flagella_gym.parameters import preset  # noqa: E402
from flagella_gym.simulation import simulate  # noqa: E402


def main(out: str = "fig6.png") -> None:
    params = preset("bull-sperm", sp=1.0)
    ds = simulate("chemoeh", params, 60.0)
    m = swimming_measures(ds)
    recent = ds.sel(time=slice(60.0 - 4 * m["period"], None))
    head = head_centre(recent)
    fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    for k in np.linspace(0, recent.sizes["time"] - 1, 9).astype(int):
        ax.plot(recent["x"][k], recent["y"][k], color="0.6", lw=1)
    ax.plot(head[:, 0], head[:, 1], color="tab:red", lw=2, label="head centre")
    ax.set(aspect="equal", xlabel="x (L)", ylabel="y (L)",
           title=f"bull sperm, Sp = 1: v^h = {m['head_velocity']:.4f} L/τ, "
                 f"{m['distance_per_beat']:.3f} L per beat, head first: {m['head_first']}")
    ax.legend()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}; v^h = {m['head_velocity']:.4f} L/tau, q = {m['wavenumber']:.2f}, "
          f"H = {m['decoupling_ratio']:.2e}")


if __name__ == "__main__":
    main(*sys.argv[1:])
