import pytest

from flagella_gym.parameters import MotorParams, SwimmerParams, preset
from flagella_gym.simulation import SolverOptions


@pytest.mark.parametrize("name, value, fragment", [
    ("eta", 1.5, "eta must be a finite number in (0, 1)"),
    ("eta", 0.0, "eta must be a finite number in (0, 1)"),
    ("zeta", -0.1, "zeta must be a finite number in (0, inf)"),
    ("mu_a", float("nan"), "mu_a must be a finite number in [0, inf)"),
    ("mu", -1.0, "mu must be a finite number in [0, inf)"),
    ("f_star", 0.0, "f_star must be a finite number in (0, inf)"),
    ("curvature", float("inf"), "curvature must be a finite number"),
])
def test_bad_values_name_the_parameter_and_range(name, value, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[")):
        MotorParams(**{name: value})


def test_replace_revalidates_and_objects_are_frozen():
    p = preset("bull-sperm")
    assert p.replace(mu_a=2500.0).mu_a == 2500.0
    with pytest.raises(ValueError, match="eta"):
        p.replace(eta=2.0)
    with pytest.raises(AttributeError):
        p.mu = 3.0  # type: ignore[misc]
    assert hash(p) == hash(preset("bull-sperm"))


def test_no_motors_needs_internal_friction():
    with pytest.raises(ValueError, match="lam"):
        MotorParams(mu_a=0.0)
    MotorParams(mu_a=0.0, lam=1.0)


def test_swimmer_geometry_ranges():
    with pytest.raises(ValueError, match="head_minor"):
        SwimmerParams(head_major=0.05, head_minor=0.06)
    with pytest.raises(ValueError, match="sp must be"):
        SwimmerParams(sp=0.0)
    assert SwimmerParams(sp=2.0).motor() == MotorParams()


def test_solver_options_validation():
    with pytest.raises(ValueError, match="points must be an integer in"):
        SolverOptions(points=3)
    with pytest.raises(ValueError, match="rtol"):
        SolverOptions(rtol=0.5)
