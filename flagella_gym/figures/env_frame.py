"""The ``rgb_array`` frame of a swimmer env (``env.render()``): the field (log colour scale), the
head path and the swimmer in the lab frame, centred on the head."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..envs.fields import FIELD_CMAP, LOG_C_LIMITS  # noqa: E402

__all__ = ["render_frame"]


def render_frame(env, size: int = 480, half_width: float = 6.0) -> np.ndarray:
    """(size, size, 3) uint8 image centred on the head, ``half_width`` L each side."""
    fields = env.simulation.fields()
    head = env.head_state()["head"]
    fig = plt.figure(figsize=(size / 100, size / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    lo, hi = head - half_width, head + half_width
    field = getattr(env, "field", None)
    if field is not None:
        xs = np.linspace(lo[0], hi[0], 120)
        ys = np.linspace(lo[1], hi[1], 120)
        log_c = field.log_concentration(xs, ys)
        ax.imshow(log_c, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]),
                  cmap=FIELD_CMAP, vmin=LOG_C_LIMITS[0], vmax=LOG_C_LIMITS[1])
        ax.plot(*env.source, marker="*", color="gold", markersize=14, markeredgecolor="k")
    path = np.array(env._path)
    ax.plot(path[:, 0], path[:, 1], color="tab:orange", lw=1.5)
    ax.plot(fields["x"], fields["y"], color="k", lw=2)
    ax.add_patch(plt.Circle(head, env.base_params.head_major, color="tab:blue"))
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), aspect="equal")
    ax.axis("off")
    fig.canvas.draw()
    frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return frame
