"""A chemotaxis episode drawn (the demo's ``chemotaxis.png``): the head path over the field and
the approach to the source."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..envs.fields import FIELD_CMAP, LOG_C_LIMITS  # noqa: E402

__all__ = ["plot_chemotaxis_episode"]


def plot_chemotaxis_episode(env, distances: np.ndarray, path: str, name: str) -> None:
    """The head path over the concentration field (left) and the distance to the source
    against time (right) of a finished Chemotaxis-v0 episode ``env`` (unwrapped);
    ``distances`` (k, 2) = (time τ, distance L); ``name`` is the controller's; writes
    ``path`` (PNG)."""
    head_path = np.array(env.head_path())
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.8), constrained_layout=True)
    lo = np.minimum(head_path.min(0), env.source) - 1.5
    hi = np.maximum(head_path.max(0), env.source) + 1.5
    xs, ys = np.linspace(lo[0], hi[0], 200), np.linspace(lo[1], hi[1], 200)
    mesh = ax.pcolormesh(xs, ys, env.field.log_concentration(xs, ys), cmap=FIELD_CMAP,
                         vmin=LOG_C_LIMITS[0], vmax=LOG_C_LIMITS[1], shading="auto",
                         rasterized=True)
    fig.colorbar(mesh, ax=ax, label="log10 concentration")
    ax.add_patch(plt.Circle(env.source, env.source_radius, fill=False, color="goldenrod"))
    ax.plot(*env.source, marker="*", color="gold", markersize=14, markeredgecolor="k")
    ax.plot(head_path[:, 0], head_path[:, 1], color="tab:orange", lw=1.5, label="head path")
    f = env.swimmer_fields()
    ax.plot(f["x"], f["y"], color="k", lw=1.5, label="flagellum (end)")
    ax.set(aspect="equal", xlabel="x (L)", ylabel="y (L)", title=f"Chemotaxis-v0, {name}")
    ax.legend(loc="best", fontsize=8)
    if distances.size:
        bx.plot(distances[:, 0], distances[:, 1], color="tab:blue")
    bx.axhline(env.source_radius, color="goldenrod", ls="--", label="source radius")
    bx.set(xlabel="time (τ)", ylabel="distance to source (L)", title="approach")
    bx.legend(loc="best", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
