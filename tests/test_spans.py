"""The documented action spans: refused beyond the measured well-posed region, and episodes of
random extreme actions at the maxima that run to their end (issue 15)."""

import json
import os

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401
from flagella_gym.rungs.spans import MAX_SPANS

ALL_ACTIONS = ("activity", "viscosity", "asymmetry")
MAP = os.path.join(os.path.dirname(flagella_gym.__file__), "data", "wellposedness.json")


@pytest.mark.parametrize("model", ["decoupled", "chemoeh"])
@pytest.mark.parametrize("name, value", [("activity_span", 4.0), ("max_curvature", 2.0),
                                         ("viscosity_span", 4.0)])
def test_spans_beyond_the_documented_maxima_are_refused_by_name(model, name, value):
    with pytest.raises(ValueError, match=rf"{name} must be in .*{MAX_SPANS[name]:g}\]") as err:
        gym.make("flagella_gym/Chemotaxis-v0", model=model, actions=ALL_ACTIONS,
                 **{name: value})
    # the message gives the region: the valid range of the other spans
    others = [k for k in MAX_SPANS if k != name]
    assert all(f"{k} ≤ {MAX_SPANS[k]:g}" in str(err.value) for k in others)


def test_documented_maxima_are_what_the_shipped_map_measured():
    """The maxima reach the issue's floor (activity 3, curvature 1.5, viscosity as before); the
    shipped map measured them: at constant controls every grid point completed and beats
    exactly where μa is above the Hopf threshold; under switching the default spans never
    failed, and the maxima were run at every control interval on both models with at most
    0.1 % of their steps failing (docs/wellposedness.md)."""
    from flagella_gym.envs.base import default_params
    from flagella_gym.physics.stability import critical_activity
    assert MAX_SPANS["activity_span"] >= 3.0 and MAX_SPANS["max_curvature"] >= 1.5
    assert MAX_SPANS["viscosity_span"] >= 2.0
    data = json.load(open(MAP))
    p = default_params()
    crit = critical_activity(p.mu, p.eta, p.zeta, p.f_star)
    for model in ("decoupled", "chemoeh"):
        rows = data["constant"][model]
        assert len(rows) >= 35 and all(r["status"] == "completed" for r in rows)
        assert all(r["beats"] == (r["mu_a"] > crit) for r in rows)
        assert max(r["mu_a"] for r in rows) >= MAX_SPANS["activity_span"] * p.mu_a
        assert max(r["curvature"] for r in rows) >= MAX_SPANS["max_curvature"]
        cases = data["stress"][model]
        default = [c for c in cases if c["activity_span"] == 1.5 and c["max_curvature"] == 0.5]
        maxima = [c for c in cases if c["activity_span"] == MAX_SPANS["activity_span"]
                  and c["max_curvature"] == MAX_SPANS["max_curvature"]]
        assert {c["interval"] for c in maxima} == {c["interval"] for c in default} >= {0.05,
                                                                                       0.5, 5.0}
        assert sum(c["failures"] for c in default) == 0
        # the target at the maxima, every interval: at most 0.1 % of steps fail
        assert sum(c["failures"] for c in maxima) <= 1e-3 * sum(c["steps"] for c in maxima)


def _extreme_episode(model: str, steps: int, interval: float, seed: int = 0) -> dict:
    env = gym.make("flagella_gym/Chemotaxis-v0", model=model, actions=ALL_ACTIONS,
                   control_interval=interval, max_time=steps * interval, domain_radius=1e6,
                   **MAX_SPANS)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for k in range(steps):
        obs, _, terminated, truncated, info = env.step(
            rng.choice([-1.0, 1.0], 3).astype(np.float32))
        assert not info["solver_failed"], info.get("failure_reason")
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            break
    return {"steps": k + 1, "time": info["time"], "terminated": terminated}


def test_extreme_actions_at_the_maxima_run_to_the_end_on_the_decoupled_model():
    out = _extreme_episode("decoupled", steps=60, interval=0.5)
    assert out["terminated"] or out["time"] == pytest.approx(30.0)


@pytest.mark.slow
def test_extreme_actions_at_the_maxima_run_to_the_end_on_chemoeh():
    out = _extreme_episode("chemoeh", steps=60, interval=0.5)
    assert out["terminated"] or out["time"] == pytest.approx(30.0)
