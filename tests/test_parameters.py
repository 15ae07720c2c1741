import argparse
import dataclasses
from pathlib import Path

import pytest

from flagella_gym.cli import _add_declared, _model_params, build_parser
from flagella_gym.parameters import (
    MotorParams,
    SwimmerParams,
    declared,
    parameter,
    preset,
    valid_values,
)
from flagella_gym.simulation import SolverOptions
from flagella_gym.simulation.options import REGENERATE_DOCS, parameter_documentation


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


def test_cli_flags_and_help_come_from_the_declarations():
    """Every declared field of the model's parameters and of SolverOptions is a flag of
    `simulate MODEL`, with its declared help and valid values; a given flag reaches the
    parameters; a field declared on a new class makes its own flag."""

    parser = build_parser()
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    simulate = next(a for a in subparsers.choices["simulate"]._actions
                    if isinstance(a, argparse._SubParsersAction))
    for model, cls in (("rd", MotorParams), ("chemoeh", SwimmerParams),
                       ("decoupled", SwimmerParams)):
        actions = {a.dest: a for a in simulate.choices[model]._actions}
        for f in declared(cls) + declared(SolverOptions):
            action = actions[f.name]
            assert f.metadata["help"] in action.help
            assert isinstance(f.default, bool) or valid_values(f) in action.help
            flag = f"--{'no-' if f.default is True else ''}{f.name.replace('_', '-')}"
            assert flag in action.option_strings
        if cls is MotorParams:
            assert "sp" not in actions
    args = parser.parse_args(["simulate", "decoupled", "--preset", "mbo2", "--head-minor",
                              "0.03", "--no-feedback", "--points", "31"])
    params = _model_params(args)
    assert (params.mu_a, params.head_minor, params.feedback) == (490.0, 0.03, False)

    @dataclasses.dataclass(frozen=True)
    class Extra:
        drag_ratio: float = parameter(0.5, "a new declared number", low=0.0, high=1.0)
    p = argparse.ArgumentParser()
    _add_declared(p, Extra)
    assert p.parse_args(["--drag-ratio", "0.25"]).drag_ratio == 0.25
    help_text = next(a.help for a in p._actions if a.dest == "drag_ratio")
    assert help_text == "a new declared number; [0, 1], default 0.5"


def test_the_docs_parameter_tables_are_the_declarations(capsys):
    path = Path(__file__).parents[1] / "docs" / "parameters.md"
    assert path.read_text() == parameter_documentation(), f"regenerate it: {REGENERATE_DOCS}"
    # the command REGENERATE_DOCS names prints exactly the page
    from flagella_gym.cli import main
    assert main(["parameters"]) == 0
    assert capsys.readouterr().out == path.read_text()


def test_presets_with_a_swimmers_sp_in_one_call():
    assert preset("bull-sperm", sp=2.0) == SwimmerParams(mu=100.0, mu_a=2000.0, eta=0.34,
                                                         zeta=0.6, sp=2.0)
    assert isinstance(preset("mbo2", swimmer=True), SwimmerParams)
    assert type(preset("mbo2", mu_a=500.0)) is MotorParams
