"""Chemoattractant fields: analytic gradients against central differences, profiles."""

import numpy as np
import pytest

from flagella_gym.envs.fields import GaussianBlob, LinearGradient, PointSource

FIELDS = [PointSource(source=(1.0, -2.0), core=0.5), GaussianBlob(source=(3.0, 1.0), width=2.0),
          LinearGradient(slope=(0.05, -0.02), reference=(0.0, 0.0))]


@pytest.mark.parametrize("field", FIELDS, ids=lambda f: type(f).__name__)
def test_gradient_matches_central_differences(field):
    rng = np.random.default_rng(0)
    points = rng.uniform(-8, 8, size=(200, 2))
    h = 1e-6
    numeric = np.stack([(field.concentration(points + h * e) - field.concentration(points - h * e))
                        / (2 * h) for e in np.eye(2)], axis=-1)
    np.testing.assert_allclose(field.gradient(points), numeric, atol=1e-6)


def test_point_source_is_one_over_r_outside_its_core():
    field = PointSource(source=(0.0, 0.0), core=0.5)
    r = np.array([0.1, 0.5, 1.0, 4.0])
    c = field.concentration(np.stack([r, np.zeros_like(r)], axis=1))
    np.testing.assert_allclose(c, [1.0, 1.0, 0.5, 0.125])


def test_shapes_and_validation():
    grid = np.zeros((3, 4, 2))
    for field in FIELDS:
        assert field.concentration(grid).shape == (3, 4)
        assert field.gradient(grid).shape == (3, 4, 2)
    with pytest.raises(ValueError, match="core must be"):
        PointSource(core=0.0)
    with pytest.raises(ValueError, match="width must be"):
        GaussianBlob(width=-1.0)
