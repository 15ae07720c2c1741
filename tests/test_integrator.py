"""The compiled BDF integrator as a whole: the same limit cycle as IDA, output times that do not
change the trajectory, snapshots inside an IDA hand-over window."""

import pickle
from pathlib import Path

import numpy as np
import pytest

import flagella_gym  # noqa: F401  (registers the envs)
from flagella_gym.analysis import r_squared
from flagella_gym.analysis.summary import mode_of
from flagella_gym.parameters import preset
from flagella_gym.simulation import Simulation, SolverOptions, simulate


def test_bdf_and_ida_reach_the_same_bull_sperm_limit_cycle():
    params = preset("bull-sperm")
    runs = {name: simulate("rd", params, 60.0, options=SolverOptions(integrator=name))
            for name in ("bdf", "ida")}
    slack = 10 * SolverOptions().atol_motors    # IDA keeps n ≥ 0 to about its tolerance
    for ds in runs.values():
        assert ds.attrs["status"] == "completed"
        for n in (ds["n_plus"], ds["n_minus"]):
            assert -slack <= float(n.min()) and float(n.max()) <= 1.0
    assert float(runs["bdf"]["n_plus"].min()) >= 0.0       # the BDF's outputs are clipped
    assert r_squared(mode_of(runs["bdf"]).mode, mode_of(runs["ida"]).mode) > 0.999
    assert runs["bdf"].attrs["solver_steps"] > 0


#: Without stiff decay the compiled BDF hands the bull-sperm set's runaway detachments to IDA
#: (about one window per 2.5 τ): the tests of the hand-over machinery run so.
HANDING_OVER = SolverOptions(stiff_decay=0.0)


@pytest.mark.parametrize("options", [SolverOptions(), HANDING_OVER],
                         ids=["stiff-decay", "ida-windows"])
def test_bdf_output_times_do_not_change_the_trajectory(options):
    """Outputs are interpolated and IDA windows start from accepted steps only: a run advanced
    in odd chunks equals the one-piece run bit for bit (15 τ include runaway detachments:
    passed by stiff decay, or IDA hand-overs without it)."""
    params = preset("bull-sperm")
    whole = Simulation("rd", params, options)
    whole.advance(15.0)
    pieces = Simulation("rd", params, options)
    for t in np.arange(0.37, 15.0, 0.37):
        pieces.advance(float(t))
    pieces.advance(15.0)
    assert (whole.statistics()["ida_fallbacks"] >= 1) == (options.stiff_decay == 0.0)
    np.testing.assert_array_equal(whole.state[0], pieces.state[0])


def test_snapshot_inside_an_ida_window_changes_nothing():
    """A snapshot taken while IDA integrates a hand-over window (the second: the original
    reuses its IDA object, the copy starts a new one): the original continues as an untouched
    twin, and the restored copy (which re-runs the window from its start) exactly as both."""
    params = preset("bull-sperm")
    twin, sim = Simulation("rd", params, HANDING_OVER), Simulation("rd", params, HANDING_OVER)
    t = 0.0
    while not (sim.solver.in_ida_window and sim.statistics()["ida_fallbacks"] == 2):
        t += 2e-4
        sim.advance(t)
        twin.advance(t)
        assert t < 15.0, "no second IDA window in 15 τ"
    copy = Simulation.restore(pickle.loads(pickle.dumps(sim.snapshot())))
    assert copy.solver.in_ida_window
    for run in (twin, sim, copy):
        run.advance(t + 3.0)              # through the window's end and a later window
    assert twin.statistics()["ida_fallbacks"] >= 3
    np.testing.assert_array_equal(sim.state[0], twin.state[0])
    np.testing.assert_array_equal(copy.state[0], twin.state[0])
    assert copy.statistics()["steps"] == twin.statistics()["steps"]


def test_stiff_decay_passes_a_runaway_collapse_without_ida():
    """The failure examined in docs/wellposedness.md (decoupled swimmer at the span maxima, C
    switched from −1.5 to +1.5; its beat is this RD state): 1.4e-3 τ after the restart the
    tip's plus team runs away (detachment rate 1e6 → 1e20 /τ).  Resolving it, the BDF step
    collapses and the collapse goes to IDA windows (which failed at h ≈ 4e-18 while the RD
    Jacobian was taken by difference quotients); with stiff decay the compiled BDF passes it
    alone, and the team lands detached, at the state the resolved passage reaches."""
    from flagella_gym.numerics.solver import SolverFailure
    from flagella_gym.parameters import MotorParams
    from flagella_gym.simulation import Snapshot
    data = np.load(Path(__file__).parent / "data" / "rd_runaway_collapse.npz")
    params = MotorParams(mu=float(data["mu"]), mu_a=float(data["mu_a"]), eta=float(data["eta"]),
                         zeta=float(data["zeta"]), curvature=float(data["curvature"]))
    t0 = float(data["t"])

    def restored(options):
        return Simulation.restore(Snapshot("rd", params, options, t0, data["y"], data["yp"],
                                           np.zeros(3)))

    resolved = restored(SolverOptions(points=51, stiff_decay=0.0))
    try:
        resolved.advance(t0 + 0.01)
    except SolverFailure:
        resolved = None
    else:
        assert resolved.statistics()["ida_fallbacks"] > 0
    sim = restored(SolverOptions(points=51))
    sim.advance(t0 + 0.01)
    assert sim.statistics()["ida_fallbacks"] == 0
    f = sim.fields()
    for n in (f["n_plus"], f["n_minus"]):
        assert np.all(np.isfinite(n)) and n.min() >= 0.0 and n.max() <= 1.0
    assert f["n_plus"][-1] < 1e-6 < f["n_minus"][-1]
    if resolved is not None:    # passed, not resolved: within 0.2 % of each field
        g = resolved.fields()
        for name in ("gamma", "n_plus", "n_minus"):
            assert np.abs(f[name] - g[name]).max() < 2e-3 * np.abs(g[name]).max(), name


def _saved_decoupled_state(name: str):
    """(params, t0, restored) of a saved decoupled state ``tests/data/NAME.npz`` (51 nodes):
    restored() makes a fresh simulation of it."""
    from flagella_gym.parameters import SwimmerParams
    from flagella_gym.simulation import Snapshot
    data = np.load(Path(__file__).parent / "data" / f"{name}.npz")
    params = SwimmerParams(**{k[len("param_"):]: data[k].item() for k in data.files
                              if k.startswith("param_")})
    t0 = float(data["t"])

    def restored():
        return Simulation.restore(Snapshot("decoupled", params, SolverOptions(points=51), t0,
                                           data["y"], data["yp"], data["pose"]))
    return params, t0, restored


def _snap_through():
    """A saved decoupled state right after C jumped from −1.5 to +1.5 at the spans' maxima
    (distal motors detached)."""
    return _saved_decoupled_state("decoupled_snap_through")


def _check_snapped(sim, params, tip_before):
    f = sim.fields()
    for n in (f["n_plus"], f["n_minus"]):
        assert np.all(np.isfinite(n)) and n.min() >= 0.0 and n.max() <= 1.0
    # the snap: with its motors let go, the tip relaxes toward the static curvature, γ(L) = C L
    assert abs(f["gamma"][-1] - params.curvature) < 0.5 * abs(tip_before - params.curvature)


def test_a_fresh_bdf_start_passes_a_snap_through_without_ida():
    """The step-size collapse after the jump belongs to the step history: BDF restarted at its
    last accepted step (consistent y', order 1) passes the 0.05 τ step without an IDA window."""
    params, t0, restored = _snap_through()
    sim = restored()
    tip_before = sim.fields()["gamma"][-1]
    sim.advance(t0 + 0.05)
    stats = sim.statistics()
    assert stats["fresh_restarts"] >= 1 and stats["ida_fallbacks"] == 0
    _check_snapped(sim, params, tip_before)


@pytest.mark.slow
def test_bdf_takes_back_a_window_where_ida_stalls_in_a_snap_through(monkeypatch):
    """The same step without the fresh start: IDA, handed the window, stalls after passing
    part of it; BDF, restarted where IDA stopped (twice), passes the rest.  Without that
    hand-back too the step fails.  Run without the drag floor (the paper's λ = 0 taken
    literally), with which IDA passes this window.  Slow: each stalled window costs IDA its
    full budget."""
    from flagella_gym.numerics import bdf
    from flagella_gym.numerics.solver import SolverFailure
    from flagella_gym.physics import rd_dae
    monkeypatch.setattr(rd_dae, "sliding_drag_floor", lambda params: 0.0)
    params, t0, restored = _snap_through()
    monkeypatch.setattr(bdf.BDFSolver, "_restart_fresh", lambda self: False)
    sim = restored()
    tip_before = sim.fields()["gamma"][-1]
    sim.advance(t0 + 0.05)
    stats = sim.statistics()
    assert stats["ida_fallbacks"] >= 1 and stats["ida_resumes"] >= 1
    _check_snapped(sim, params, tip_before)

    def give_up(self, failure):
        raise failure
    monkeypatch.setattr(bdf.BDFSolver, "_resume_after_window", give_up)
    with pytest.raises(SolverFailure):
        restored().advance(t0 + 0.05)


def test_a_consistent_restart_exists_next_to_a_team_at_the_exponent_cap(saved_chemoeh_switch):
    """A saved chemoEH state (spans at their maxima) whose action change -- μa 6000 → 667 and
    C −1.5 → +1.5 at once -- leaves a motor team at the detachment exponent's cap (residual
    rows of ~1e129 at the old y').  The consistent restart must find the state that exists
    there (it did not while difference increments were scaled by the largest row of their
    band, ~1e120 for a shear-rate column), and the 0.05 τ step then runs."""
    from flagella_gym.numerics.consistency import consistent_state
    snap, after = saved_chemoeh_switch("chemoeh_switch_at_the_cap")
    t0 = snap.t
    sim = Simulation.restore(snap)
    sim.set_params(after)
    y, yp = sim.state
    # consistent: solved again from the restart state, Newton stays where it is
    model = sim._model
    p = model.pack_params(after, 51)
    again = consistent_state(model.residual, p, t0, y, yp, model.algebraic_mask(51),
                             model.lband, model.uband)
    np.testing.assert_allclose(again[1], yp, rtol=1e-6, atol=1e-6 * np.abs(yp).max())
    sim.advance(t0 + 0.05)
    f = sim.fields()
    for n in (f["n_plus"], f["n_minus"]):
        assert np.all(np.isfinite(n)) and n.min() >= 0.0 and n.max() <= 1.0


def test_the_drag_floor_is_the_models_drag_above_it_and_smooth_below():
    """rd_dae.floored_drag: the sliding drag itself from twice the floor up, C¹ at 2·floor and at
    0, never below the floor; the floor is DRAG_FLOOR_FRACTION of the rest drag μa ζ·2n₀ with
    n₀ = η/(η + (1 − η) e^{f*}) (docs/model.md §2); no floor leaves every drag as it
    is, but for a drag of exactly 0 (rd_dae.DRAG_FLOOR)."""
    from flagella_gym.physics import rd_dae
    f = 0.5
    knee, bend = 2 * f, 1 / (4 * f)

    def g(d):
        return rd_dae.floored_drag(d, knee, bend)
    for d in (1.0, 1.0 + 1e-12, 7.0, 1e6):
        assert g(d) == d
    assert g(0.0) == f and g(-3.0) == f
    eps = 1e-7
    assert abs(g(2 * f + eps) - g(2 * f - eps)) < 3 * eps                 # continuous
    assert abs((g(2 * f - eps) - g(2 * f - 2 * eps)) / eps - 1.0) < 1e-6    # slope 1 at 2f
    assert abs(g(eps) - f) < 1e-12                                        # slope 0 at 0
    values = [g(d) for d in np.linspace(0.0, 2 * f, 101)]
    assert np.all(np.diff(values) >= 0.0) and min(values) == f
    for d in (-3.0, 1e-9, 5.0):
        assert rd_dae.floored_drag(d, 0.0, 0.0) == d
    assert rd_dae.floored_drag(0.0, 0.0, 0.0) == rd_dae.DRAG_FLOOR
    params = preset("bull-sperm")
    n0 = params.eta / (params.eta + (1 - params.eta) * np.exp(params.f_star))
    floor = rd_dae.DRAG_FLOOR_FRACTION * params.mu_a * params.zeta * 2 * n0
    assert rd_dae.sliding_drag_floor(params) == pytest.approx(floor, rel=1e-14)
    assert rd_dae.drag_floor_coefficients(params) == pytest.approx((2 * floor, 0.25 / floor))


def test_the_drag_floor_does_not_touch_a_beat_that_stays_away_from_it(monkeypatch):
    """The bull-sperm beat (runaway detachments included) never brings a node's drag near the
    floor: 20 τ with and without it are identical bit for bit."""
    from flagella_gym.physics import rd_dae
    params = preset("bull-sperm")
    with_floor = simulate("rd", params, 20.0)
    monkeypatch.setattr(rd_dae, "sliding_drag_floor", lambda params: 0.0)
    without = simulate("rd", params, 20.0)
    for name in ("gamma", "n_plus", "n_minus"):
        np.testing.assert_array_equal(with_floor[name].values, without[name].values)


def test_the_drag_floor_keeps_a_switch_out_of_the_singular_limit(monkeypatch):
    """A saved decoupled state (spans at their maxima, μa = 667) right after C flipped from
    −1.5 to +1.5: at the tip the minus team has let go and the loaded plus team is letting go,
    so n̄ → 0 and, with no internal friction, the shear rate ∝ 1/n̄ runs away with the
    detachment it drives.  With the drag floor the 0.05 τ step passes in BDF alone and the
    tip relaxes toward the new static curvature; without it (the paper's λ = 0 taken
    literally) the step fails, in BDF and in IDA."""
    from flagella_gym.numerics.solver import SolverFailure
    from flagella_gym.physics import rd_dae
    params, t0, restored = _saved_decoupled_state("decoupled_singular_limit")
    sim = restored()
    tip_before = sim.fields()["gamma"][-1]
    sim.advance(t0 + 0.05)
    assert sim.statistics()["ida_fallbacks"] == 0
    _check_snapped(sim, params, tip_before)

    monkeypatch.setattr(rd_dae, "sliding_drag_floor", lambda params: 0.0)
    with pytest.raises(SolverFailure):
        restored().advance(t0 + 0.05)
