"""The main job (``flagella-gym demo``): one chemotaxis episode, recorded and drawn.

The shipped PPO policy steers when it is installed, else the scripted curvature-modulation
controller; the episode is recorded to rerun (``chemotaxis-0000.rrd``) and drawn
(``chemotaxis.png``: the head path over the concentration field, and distance to the source
against time).
"""

from __future__ import annotations

import os

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .agents.evaluation import build_policy, run_episode  # noqa: E402
from .agents.training import SHIPPED_POLICY, policy_config  # noqa: E402
from .envs.fields import FIELD_CMAP, LOG_C_LIMITS  # noqa: E402
from .recording import RecordEpisode  # noqa: E402

__all__ = ["run_demo"]


def run_demo(out: str, model: str = "decoupled", seed: int = 10_000,
             log=print) -> dict:
    """Run, record and draw one episode into folder ``out``; returns the summary."""
    import flagella_gym  # noqa: F401
    shipped = os.path.exists(SHIPPED_POLICY)
    config = policy_config(SHIPPED_POLICY) if shipped else None
    env_kwargs = dict(config.env_kwargs if config else {"control_interval": 2.0}, model=model)
    env = RecordEpisode(gym.make("flagella_gym/Chemotaxis-v0", **env_kwargs), out,
                        name_prefix="chemotaxis")
    policy = build_policy(("shipped", SHIPPED_POLICY) if shipped else ("scripted", None), env)
    name = "shipped PPO policy" if shipped else "scripted curvature controller"
    log(f"Chemotaxis-v0 ({model} swimmer, bull-sperm beat, Sp = 1), steered by the {name}, "
        f"seed {seed} ...")
    distances: list[tuple[float, float]] = []
    outcome = run_episode(env, policy, seed, on_step=lambda o, a, r, info: distances.append(
        (info["time"], info["distance_to_source"])))
    unwrapped = env.unwrapped
    png = os.path.join(out, "chemotaxis.png")
    _draw(unwrapped, np.array(distances), png, name)
    env.close()
    summary = {"policy": name, "model": model, "seed": seed, "success": outcome.success,
               "time": outcome.time, "final_distance": outcome.final_distance,
               "return": outcome.episode_return, "steps": outcome.steps,
               "solver_failed": outcome.solver_failed,
               "rerun": os.path.abspath(env.paths[0]), "plot": os.path.abspath(png)}
    verdict = "reached the source" if outcome.success else "did not reach the source"
    log(f"{verdict} after {outcome.time:.0f} τ ({outcome.steps} steps), final distance "
        f"{outcome.final_distance:.2f} L, return {outcome.episode_return:.2f}; wrote "
        f"{env.paths[0]} and {png}")
    return summary


def _draw(env, distances: np.ndarray, path: str, name: str) -> None:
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
