"""The model registry: each model implements the Model protocol with a Body, and a model
registered from outside the package (a toy DAE on a fixed frame) runs through Simulation,
simulate and the batched driver without touching any other module."""

import math
from dataclasses import asdict, dataclass, replace

import numpy as np
import pytest

from flagella_gym import models
from flagella_gym.models import Body, FixedFrame, Model, get_model, register, unregister
from flagella_gym.parameters import parameter, validate
from flagella_gym.simulation import Simulation, SolverOptions, simulate
from flagella_gym.simulation.batch import advance_all


def test_the_package_models_implement_the_protocols():
    for name in ("rd", "chemoeh", "decoupled"):
        model = get_model(name)
        assert isinstance(model, Model) and model.name == name
        assert isinstance(model.new_body(model.params_type()), Body)
    with pytest.raises(ValueError, match="model must be one of"):
        get_model("nope")


@dataclass(frozen=True)
class ToyParams:
    rate: float = parameter(0.5, "decay rate k", unit="1/τ", low=0.0, low_open=True)

    def __post_init__(self):
        validate(self)

    def replace(self, **changes):
        return replace(self, **changes)

    def as_dict(self):
        return asdict(self)


class ToyModel:
    """a_t = −k a (differential), b = 2a (algebraic), per node: exactly a0 e^{−kt}."""

    name, summary, params_type = "toy", "exponential decay with an algebraic twin", ToyParams
    lband = uband = 1

    @staticmethod
    def residual(t, y, yp, r, p):
        r[0::2] = yp[0::2] + p[0] * y[0::2]
        r[1::2] = y[1::2] - 2.0 * y[0::2]

    def pack_params(self, params, points):
        return np.array([params.rate])

    def algebraic_mask(self, points):
        return np.tile([False, True], points)

    def motor_mask(self, points):
        return np.zeros(2 * points, dtype=bool)

    def shape_mask(self, points):
        return ~self.algebraic_mask(points)

    def start(self, params, points):
        y = np.zeros(2 * points)
        y[0::2] = 1.0 + np.linspace(0.0, 1.0, points)
        return y

    def consistent(self, t, y, yp, params, points):
        y, yp = y.copy(), yp.copy()
        y[1::2] = 2.0 * y[0::2]
        yp[0::2] = -params.rate * y[0::2]
        yp[1::2] = 2.0 * yp[0::2]
        return y, yp

    def fields(self, states, params, s):
        return {"a": states[..., 0::2], "b": states[..., 1::2]}

    def structure_params(self, points):
        return self.pack_params(ToyParams(), points)

    def atol(self, points, shape, motors, algebraic):
        return np.full(2 * points, 1e-10)

    def new_body(self, params):
        return FixedFrame()


@pytest.fixture
def toy():
    model = register(ToyModel())
    yield model
    unregister("toy")


def test_a_registered_toy_model_runs_through_simulation_simulate_and_the_batch(toy):
    options = SolverOptions(points=5, integrator="ida", rtol=1e-8)
    a0 = 1.0 + np.linspace(0.0, 1.0, 5)
    sim = Simulation("toy", ToyParams(rate=0.5), options)
    sim.advance(2.0)
    f = sim.fields()
    np.testing.assert_allclose(f["a"], a0 * math.exp(-1.0), rtol=1e-6)
    np.testing.assert_allclose(f["b"], 2.0 * f["a"], rtol=1e-9)
    np.testing.assert_array_equal(sim.pose, np.zeros(3))
    sim.set_params(ToyParams(rate=2.0))                  # made consistent by the model
    sim.advance(2.5)
    np.testing.assert_allclose(sim.fields()["a"], a0 * math.exp(-1.0 - 1.0), rtol=1e-6)

    ds = simulate("toy", ToyParams(rate=1.0), 1.0, options=options, save_every=0.25)
    np.testing.assert_allclose(ds["a"].values, a0[None] * np.exp(-ds["time"].values)[:, None],
                               rtol=1e-6)
    assert ds.attrs["model"] == "toy" and ds.attrs["rate"] == 1.0

    sims = [Simulation("toy", ToyParams(rate=k), options) for k in (0.5, 1.5)]
    assert advance_all(sims, [1.0, 2.0]) == ["", ""]
    for s, (k, t) in zip(sims, ((0.5, 1.0), (1.5, 2.0))):
        np.testing.assert_allclose(s.fields()["a"], a0 * math.exp(-k * t), rtol=1e-6)
    assert "toy" in models.model_names()


@pytest.mark.parametrize("name", ["rd", "decoupled", "chemoeh"])
def test_sensed_reads_what_the_fields_hold_at_the_sensors(name, beating):
    """The env's sensors (γ, n± at some nodes), read from the state's unknowns, equal the full
    fields there bit for bit: no body moves γ or n± into the lab frame."""
    sim = beating(name)
    index = np.array([0, 3, 7, 11])
    fields, sensed = sim.fields(), sim.sensed(index)
    for key in ("gamma", "n_plus", "n_minus"):
        np.testing.assert_array_equal(sensed[key], fields[key][index])
    assert np.ptp(sensed["gamma"]) > 0.01      # a beating shape, not a flat start
