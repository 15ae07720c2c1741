"""The documented action spans: refused beyond the measured well-posed region (per rung: the
decoupled rung stops where the fluid starts shaping the beat), and episodes of random extreme
actions at the maxima that run to their end."""

import json
import os

import gymnasium as gym
import numpy as np
import pytest

import flagella_gym  # noqa: F401
from flagella_gym.rungs.spans import DECOUPLING_LIMIT, MAX_SPANS, max_spans

ALL_ACTIONS = ("activity", "viscosity", "asymmetry")
MAP = os.path.join(os.path.dirname(flagella_gym.__file__), "data", "wellposedness.json")


@pytest.mark.parametrize("model", ["decoupled", "chemoeh"])
@pytest.mark.parametrize("name", ["activity_span", "max_curvature", "viscosity_span"])
def test_spans_beyond_the_documented_maxima_are_refused_by_name(model, name):
    maxima = max_spans(model)
    with pytest.raises(ValueError, match=rf"{name} must be in .*{maxima[name]:g}\]") as err:
        gym.make("flagella_gym/Chemotaxis-v0", model=model, actions=ALL_ACTIONS,
                 **{name: maxima[name] * 1.3})
    # the message gives the region: the valid range of the other spans
    others = [k for k in maxima if k != name]
    assert all(f"{k} ≤ {maxima[k]:g}" in str(err.value) for k in others)


def test_chemoeh_takes_sp_to_8_and_the_decoupled_rung_refuses_it_naming_the_span():
    """The contract: viscosity_span 8 about Sp = 1 on chemoEH, action +1 applies Sp = 8 and the
    episode runs; the decoupled rung, whose beat ignores Sp, refuses the span and names the
    rung that resolves it."""
    env = gym.make("flagella_gym/Swim-v0", model="chemoeh", actions=("viscosity",),
                   viscosity_span=8.0, control_interval=0.5, max_time=4.0)
    env.reset(seed=3)
    for sign in (1.0, -1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0):
        _, _, _, truncated, info = env.step(np.array([sign], np.float32))
        assert not info["solver_failed"], info.get("failure_reason")
        assert info["sp"] == pytest.approx(8.0 if sign > 0 else 1 / 8)
    assert truncated and info["time"] == pytest.approx(4.0)
    with pytest.raises(ValueError, match=r"viscosity_span must be in \(1, 2\.5\].*chemoeh"):
        gym.make("flagella_gym/Swim-v0", model="decoupled", actions=("viscosity",),
                 viscosity_span=8.0)


def test_the_decoupled_viscosity_span_ends_where_chemoeh_leaves_the_decoupling_region():
    """On the shipped map (bull sperm, 30 τ per point), chemoEH's Ĥ = std(N)/std(μγ) is below
    the paper's 5 % line at every beating point with Sp/Sp_base inside the decoupled rung's
    span, and above it at the next Sp of the grid: the span is as wide as the region allows."""
    data = json.load(open(MAP))
    base_sp = data["base"]["sp"]
    span = max_spans("decoupled")["viscosity_span"]
    rows = [r for r in data["constant"]["chemoeh"] if r["beats"]]
    inside = [r["decoupling_ratio"] for r in rows
              if 1 / span - 1e-9 <= r["sp"] / base_sp <= span + 1e-9]
    assert inside and max(inside) < DECOUPLING_LIMIT
    above = min(r["sp"] for r in rows if r["sp"] / base_sp > span + 1e-9)
    beyond = [r["decoupling_ratio"] for r in rows if r["sp"] == above]
    assert max(beyond) > DECOUPLING_LIMIT
    # and chemoEH's span reaches the widest Sp the map ran
    assert max(r["sp"] for r in rows) / base_sp >= max_spans("chemoeh")["viscosity_span"]


def test_documented_maxima_are_what_the_shipped_map_measured():
    """The maxima reach the issue's floor (activity 3, curvature 1.5, viscosity as before); the
    shipped map measured them: at constant controls every grid point completed and beats
    exactly where μa is above the Hopf threshold; under switching the default spans never
    failed, and the maxima were run at every control interval on both models with at most
    0.1 % of their steps failing (docs/wellposedness.md)."""
    from flagella_gym.envs.base import default_params
    from flagella_gym.physics.stability import critical_activity
    assert MAX_SPANS["activity_span"] >= 3.0 and MAX_SPANS["max_curvature"] >= 1.5
    assert MAX_SPANS["viscosity_span"] >= 2.0 and max_spans("chemoeh")["viscosity_span"] >= 8.0
    data = json.load(open(MAP))
    p = default_params()
    crit = critical_activity(p.mu, p.eta, p.zeta, p.f_star)
    for model in ("decoupled", "chemoeh"):
        rows = data["constant"][model]
        assert len(rows) >= 35 and all(r["status"] == "completed" for r in rows)
        top = max_spans(model)
        # inside the decoupling region the beat starts at the RD model's Hopf threshold; past
        # it the fluid's load raises the onset, but every activity of the widest box beats
        region = max_spans("decoupled")["viscosity_span"] * data["base"]["sp"]
        assert all(r["beats"] == (r["mu_a"] > crit) for r in rows if r["sp"] <= region)
        assert all(r["beats"] for r in rows if r["mu_a"] >= p.mu_a / top["activity_span"])
        assert max(r["mu_a"] for r in rows) >= top["activity_span"] * p.mu_a
        assert max(r["curvature"] for r in rows) >= top["max_curvature"]
        cases = data["stress"][model]
        default = [c for c in cases if c["activity_span"] == 1.5 and c["max_curvature"] == 0.5]
        maxima = [c for c in cases if all(c[k] == v for k, v in top.items())]
        assert {c["interval"] for c in maxima} == {c["interval"] for c in default} >= {0.05,
                                                                                       0.5, 5.0}
        assert sum(c["failures"] for c in default) == 0
        # the target at the maxima, every interval: at most 0.1 % of steps fail
        assert sum(c["failures"] for c in maxima) <= 1e-3 * sum(c["steps"] for c in maxima)


def test_the_wellposedness_command_writes_a_map_over_sp_one_eighth_to_8(tmp_path, monkeypatch,
                                                                         capsys):
    """The contract: `flagella-gym wellposedness …` as the shipped map was made, its JSON
    covering Sp from 1/8 to 8 about the base -- here on a grid cut to the base activity and
    C = 0 at Sp/Sp_base 1/8, 1 and 8, with the switching cases at one interval and 10 steps
    (the full grid is the shipped map's, tested above).  chemoEH completes and beats at every
    Sp, its Ĥ rises past the decoupling limit at 8 (docs/model.md §5.3), and random extreme
    actions at the rung's maxima (viscosity_span 8) do not fail."""
    from flagella_gym.bench import wellposedness as W
    from flagella_gym.cli import main
    monkeypatch.setattr(W, "ACTIVITY_FACTORS", (1.0,))
    monkeypatch.setattr(W, "CURVATURES", (0.0,))
    monkeypatch.setattr(W, "SP_FACTORS", (0.125, 1.0, 8.0))
    monkeypatch.setattr(W, "STRESS_INTERVALS", (0.5,))
    monkeypatch.setattr(W, "STRESS_TAU", {"chemoeh": 1.0})
    out = tmp_path / "map.json"
    assert main(["wellposedness", "--store", str(tmp_path / "store"), "--out", str(out),
                 "--models", "chemoeh", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["failures"] == {"chemoeh": 0} and summary["constant_failed"] == {"chemoeh": 0}
    data = json.loads(out.read_text())
    rows = data["constant"]["chemoeh"]
    base = data["base"]["sp"]
    assert sorted(r["sp"] / base for r in rows) == pytest.approx([0.125, 1.0, 8.0])
    assert all(r["status"] == "completed" and r["beats"] for r in rows)
    ratio = {round(r["sp"] / base, 3): r["decoupling_ratio"] for r in rows}
    assert ratio[1.0] < DECOUPLING_LIMIT < ratio[8.0]
    spans = {c["viscosity_span"] for c in data["stress"]["chemoeh"]}
    assert max(spans) == max_spans("chemoeh")["viscosity_span"] == 8.0


def _extreme_episode(model: str, steps: int, interval: float, seed: int = 0) -> dict:
    env = gym.make("flagella_gym/Chemotaxis-v0", model=model, actions=ALL_ACTIONS,
                   control_interval=interval, max_time=steps * interval, domain_radius=1e6,
                   **max_spans(model))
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
