

def test_isochron_calibration_lands_on_the_mechanical_phase(small_tables):
    # Switch the base cycle at snapshots the calibration did not use (odd k) to a = +1 and
    # hold it switch_time τ: the model's phase is the decoupled beat's phase on that cycle
    # (projected), up to the half-period modulation of the phase response (~0.07 measured);
    # the offset corrected here is ~0.15 of a period.
    from flagella_gym.phase.fidelity import physical
    from flagella_gym.phase.tables import SWITCH_SNAPSHOTS
    spec = small_tables.spec
    index = (2, 1, 0)
    u = np.array([1.0, 0.0, 0.0])
    assert abs(small_tables.isochron_offset[index]) > 0.05
    base = limit_cycle("decoupled", spec.params, spec.options(), settle=spec.settle)
    ks = [k for k in (1, 3, 5, 7) if k not in SWITCH_SNAPSHOTS]
    shapes = PhaseSwimmers(small_tables, 1024)
    shapes.effective[:] = u
    shapes.phase[:] = np.arange(1024) / 1024
    cycle = shapes.fields(np.arange(spec.points))["gamma"]
    model = PhaseSwimmers(small_tables, len(ks))
    model.reset(np.ones(len(ks), bool), np.array(ks) / 16, np.zeros((len(ks), 3)))
    model.step(physical(small_tables, np.tile(u, (len(ks), 1))), spec.switch_time)
    for j, k in enumerate(ks):
        sim = Simulation.restore(base.snapshots[k])
        sim.set_params(spec.point_params(*u))
        sim.advance(sim.t + spec.switch_time)
        landed = np.argmin(np.sum((cycle - sim.fields()["gamma"]) ** 2, axis=1)) / 1024
        err = (landed - model.phase[j] + 0.5) % 1.0 - 0.5
        assert abs(err) < 0.08, (k, err)
