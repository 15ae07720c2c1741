"""Ramped control switches (flagella_gym.simulation.control_ramp): the stages, the retry after a
switch the solver cannot make at once, and what a ramp does to a switch that needs none."""

import dataclasses
import math
import pickle

import numpy as np
import pytest

from flagella_gym.simulation.control_ramp import SWITCH_RAMP, ramp_stages, stage_ends
from flagella_gym.simulation.limit_cycle import limit_cycle, place
from flagella_gym.numerics.solver import SolverFailure
from flagella_gym.parameters import MotorParams, SwimmerParams
from flagella_gym.simulation import Simulation, Snapshot, SolverOptions
from flagella_gym.simulation.batch import advance_all

BEFORE = SwimmerParams(mu_a=6000.0, sp=0.5, curvature=-1.5)
AFTER = SwimmerParams(mu_a=6000.0 / 9, sp=2.0, curvature=1.5)


def test_ramp_stages_are_geometric_in_the_scales_and_linear_in_the_rest():
    stages = ramp_stages(BEFORE, AFTER, 4)
    assert len(stages) == 4 and stages[-1] is AFTER
    middle = stages[1]
    assert middle.mu_a == pytest.approx(math.sqrt(6000.0 * 6000.0 / 9))   # 2000
    assert middle.sp == pytest.approx(1.0)
    assert middle.curvature == pytest.approx(0.0, abs=1e-15)
    assert stages[0].mu_a == pytest.approx(6000.0 * 9 ** -0.25)
    for stage in stages:     # what does not change is not touched
        assert (stage.mu, stage.eta, stage.zeta, stage.head_major) == \
            (BEFORE.mu, BEFORE.eta, BEFORE.zeta, BEFORE.head_major)
    with pytest.raises(ValueError, match="stages"):
        ramp_stages(BEFORE, AFTER, 0)


def test_a_ramp_takes_at_most_half_of_a_short_interval():
    np.testing.assert_allclose(stage_ends(1.0, 2.0), 1.0 + SWITCH_RAMP * np.arange(1, 5) / 4)
    np.testing.assert_allclose(stage_ends(1.0, 1.01), 1.0 + 0.005 * np.arange(1, 5) / 4)
    with pytest.raises(ValueError, match="t_end"):
        stage_ends(1.0, 1.0)


@pytest.fixture
def abrupt_switch(saved_chemoeh_switch) -> tuple[Snapshot, SwimmerParams]:
    """A chemoEH state of the maxima stress case (activity, viscosity, asymmetry spans 3, 2,
    1.5; 0.05 τ steps) just before μa fell 9× (6000 → 667) at Sp = 2, C = 1.5, where the
    solver once failed."""
    return saved_chemoeh_switch("chemoeh_abrupt_switch")


def _refuse_ida_windows(monkeypatch) -> None:
    """The BDF solver's IDA window refused: where BDF and its fresh start both collapse, the
    advance fails (a switch the solver cannot make at once)."""
    from flagella_gym.numerics.bdf import BDFSolver

    def refuse(self):
        raise SolverFailure("IDA window refused", self.t)
    monkeypatch.setattr(BDFSolver, "_open_ida_window", refuse)


def _without_stiff_decay(snap: Snapshot) -> Snapshot:
    """``snap`` with stiff decay off (no detached starts: BDF cannot pass a collapse itself)."""
    return dataclasses.replace(snap, options=dataclasses.replace(snap.options, stiff_decay=0.0))


def _abrupt(snap: Snapshot, after: SwimmerParams) -> Simulation:
    """``snap`` restored and switched to ``after`` with no state to go back to (the switch
    stays abrupt)."""
    sim = Simulation.restore(snap)
    sim.set_params(after)
    sim.forget_switch()
    return sim


def test_the_detached_start_passes_a_switchs_collapse_in_bdf_alone(abrupt_switch, monkeypatch):
    """The switch collapses a motor team; BDF's detached start (docs/model.md §7.5) passes
    it with neither an IDA window nor a ramp.  Without stiff decay BDF cannot, and only the
    IDA window does."""
    snap, after = abrupt_switch
    sim = _abrupt(snap, after)
    assert sim.try_advance(snap.t + 0.05) == ""
    assert sim.statistics()["ida_fallbacks"] == 0 and sim.statistics()["ramped_switches"] == 0
    plain = _without_stiff_decay(snap)
    sim = _abrupt(plain, after)
    assert sim.try_advance(snap.t + 0.05) == ""
    assert sim.statistics()["ida_fallbacks"] >= 1
    _refuse_ida_windows(monkeypatch)
    assert "IDA window refused" in _abrupt(plain, after).try_advance(snap.t + 0.05)


def test_a_switch_the_solver_cannot_make_at_once_is_made_ramped(abrupt_switch, monkeypatch):
    """Without stiff decay and with the IDA window refused, the abrupt switch fails; the
    Simulation makes it again from the state before it, ramped."""
    snap, after = abrupt_switch
    snap = _without_stiff_decay(snap)
    _refuse_ida_windows(monkeypatch)
    assert "IDA window refused" in _abrupt(snap, after).try_advance(snap.t + 0.05)

    retried = Simulation.restore(snap)
    retried.set_params(after)
    assert retried.try_advance(snap.t + 0.05) == ""
    assert retried.statistics()["ramped_switches"] == 1 and retried.params == after
    f = retried.fields()
    for n in (f["n_plus"], f["n_minus"]):
        assert np.all(np.isfinite(n)) and n.min() >= 0.0 and n.max() <= 1.0

    # the retry is the public ramp from the state before the switch, bit for bit
    ramped = Simulation.restore(snap)
    ramped.ramp_params(after, snap.t + 0.05)
    np.testing.assert_array_equal(ramped.state[0], retried.state[0])

    # and the batched driver's swimmer retries the same way
    batched = Simulation.restore(snap)
    batched.set_params(after)
    assert advance_all([batched], [snap.t + 0.05]) == [""]
    np.testing.assert_array_equal(batched.state[0], retried.state[0])
    assert batched.statistics()["ramped_switches"] == 1


def test_a_switch_that_needs_no_ramp_is_not_ramped(abrupt_switch):
    snap, after = abrupt_switch
    params = snap.params.replace(curvature=1.0)      # a small change of C at μa = 6000
    sim = Simulation.restore(snap)
    sim.set_params(params)
    assert sim.try_advance(snap.t + 0.05) == ""
    assert sim.statistics()["ramped_switches"] == 0


def test_a_ramp_perturbs_the_switch_in_proportion_to_its_length():
    """A ramp of length r is an O(r) change of the switch (the shape 2 τ after a switch of
    all three controls converges linearly to the instantaneous switch's as r → 0): halving
    r halves the difference."""
    params = SwimmerParams()
    options = SolverOptions(points=51)
    snap = place(limit_cycle("chemoeh", params, options, phases=16).snapshots[3], 0, 0, 0)
    after = params.replace(mu_a=params.mu_a * 1.5 ** 2, curvature=1.0, sp=2.0)

    def gamma_after(ramp: float) -> np.ndarray:
        sim = Simulation.restore(snap)
        if ramp:
            sim.ramp_params(after, snap.t + 2.0, ramp)
        else:
            sim.set_params(after)
            sim.advance(snap.t + 2.0)
        return sim.fields()["gamma"]

    instant = gamma_after(0.0)
    gaps = [np.abs(gamma_after(r) - instant).max() for r in (0.01, 0.005, 0.0025)]
    assert 0.0 < gaps[0] < 0.05                       # rad, against a beat of ~0.65 rad RMS
    for longer, shorter in zip(gaps, gaps[1:]):
        assert longer / shorter == pytest.approx(2.0, rel=0.15)


def _fail_first_advances(monkeypatch, sim: Simulation, count: int = 1,
                         after: int = 0) -> None:
    """After ``after`` more calls, the next ``count`` calls of ``sim``'s integrator raise
    SolverFailure: a switch the solver 'cannot make', on any model and state."""
    solver, original = sim.solver, sim.solver.advance
    calls = [0]

    def advance(t):
        calls[0] += 1
        if after < calls[0] <= after + count:
            raise SolverFailure("injected", solver.t)
        return original(t)
    monkeypatch.setattr(solver, "advance", advance)


def _rd_at(t: float) -> Simulation:
    sim = Simulation("rd", MotorParams(), SolverOptions(points=51))
    sim.advance(t)
    return sim


def test_a_ramped_decoupled_switch_goes_back_to_the_pose_before_it(monkeypatch):
    """The decoupled body moves beside the integrator: the retry restores its pose and velocity
    cache, so it ends where a ramp from the state before the switch does, bit for bit."""
    params = SwimmerParams()
    snap = place(limit_cycle("decoupled", params, SolverOptions(points=51),
                             phases=16).snapshots[5], 0.2, -0.1, 0.7)
    after = params.replace(mu_a=3000.0, curvature=-0.5)
    retried = Simulation.restore(snap)
    retried.advance(snap.t + 0.035)
    before = retried.snapshot()
    retried.set_params(after)
    # the first pose sub-step (0.01 τ) after the switch moves the pose; the second fails
    _fail_first_advances(monkeypatch, retried, after=1)
    retried.advance(before.t + 0.5)
    assert retried.statistics()["ramped_switches"] == 1
    ramped = Simulation.restore(before)
    ramped.ramp_params(after, before.t + 0.5)
    np.testing.assert_array_equal(retried.pose, ramped.pose)
    np.testing.assert_array_equal(retried.state[0], ramped.state[0])


def test_a_switch_pickled_before_its_advance_is_ramped_by_the_copy_too(monkeypatch):
    sim = _rd_at(1.0)
    sim.set_params(sim.params.replace(mu_a=3000.0))
    copy = Simulation.restore(pickle.loads(pickle.dumps(sim.snapshot())))
    for s in (sim, copy):
        _fail_first_advances(monkeypatch, s)
        s.advance(1.2)
        assert s.statistics()["ramped_switches"] == 1
    np.testing.assert_array_equal(sim.state[0], copy.state[0])


def test_a_whole_run_after_a_switch_ramps_it_as_an_advance_does(monkeypatch):
    sim, ramped = _rd_at(1.0), _rd_at(1.0)
    after = sim.params.replace(mu_a=3000.0)
    sim.set_params(after)
    _fail_first_advances(monkeypatch, sim)
    ds = sim.run(1.5, save_every=0.1)
    assert ds.attrs["status"] == "completed" and sim.statistics()["ramped_switches"] == 1
    ramped.ramp_params(after, 1.1)
    ramped.advance(1.5)
    np.testing.assert_array_equal(sim.state[0], ramped.state[0])


def test_a_failed_ramp_says_so_and_stops_at_its_stage(monkeypatch):
    sim = _rd_at(1.0)
    before = sim.params
    after = before.replace(mu_a=8000.0, curvature=1.0)
    sim.set_params(after)
    _fail_first_advances(monkeypatch, sim, 2)       # the switch and its first stage
    reason = sim.try_advance(1.05)
    assert "injected; again with the switch ramped over 0.01 τ: injected" in reason
    assert sim.statistics()["ramped_switches"] == 0   # only ramps that got through count
    assert sim.params == ramp_stages(before, after)[0] and sim.t == 1.0


def test_no_change_of_parameters_is_no_switch(monkeypatch):
    """set_params with the parameters it has (e.g. to make the rates consistent) keeps no
    state to go back to: a failure after it is the advance's own."""
    sim = _rd_at(1.0)
    sim.set_params(sim.params)
    _fail_first_advances(monkeypatch, sim)
    with pytest.raises(SolverFailure, match="injected"):
        sim.advance(1.1)
    with pytest.raises(ValueError, match="t must be"):
        sim.ramp_params(sim.params.replace(mu_a=3000.0), sim.t)
