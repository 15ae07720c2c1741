"""Sweeps on Dask (resumable, SIGKILL-safe) and fitting a waveform to a sweep."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from flagella_gym.analysis.waveforms import (
    ModeData,
    beat_plane_projection,
    centreline_angles,
    load_mode,
)
from flagella_gym.fitting.sweep_fit import fit
from flagella_gym.parameters import MotorParams
from flagella_gym.simulation import SolverOptions, simulate_rd
from flagella_gym.simulation.results import head_frame_centreline
from flagella_gym.sweeps import SweepSpec, SweepStore, load_spec, run_sweep
from flagella_gym.sweeps.runner import execute
from flagella_gym.sweeps.spec import Run

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("sweeps")

SPEC_TOML = """
model = "rd"
t_end = 30.0
points = 31
save_every = 0.02
[grid]
mu = [100.0]
mu_a = [1500.0, 2000.0, 2500.0, 3000.0]
eta = [0.34]
zeta = [0.4, 0.6]
"""


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC_TOML)
    return str(path)


def test_spec_validation_names_the_problem(tmp_path):
    with pytest.raises(ValueError, match="grid: unknown parameter 'nu'"):
        SweepSpec("rd", 10.0, {"nu": (1.0,), "mu": (1.0,), "mu_a": (1.0,), "eta": (0.3,),
                               "zeta": (0.3,)})
    with pytest.raises(ValueError, match="eta must be a finite number in \\(0, 1\\)"):
        SweepSpec("rd", 10.0, {"mu": (100.0,), "mu_a": (2000.0,), "eta": (1.5,),
                               "zeta": (0.3,)})
    with pytest.raises(ValueError, match="sp applies to the swimmer models"):
        SweepSpec("rd", 10.0, {"mu": (100.0,), "mu_a": (2000.0,), "eta": (0.3,),
                               "zeta": (0.3,), "sp": (1.0,)})
    assert len(load_spec("paper-mu10").runs()) == 25 * 13 * 10
    assert len(load_spec("paper-mu100").runs()) == 17 * 13 * 10


def _records(store):
    return {r["run_id"]: r for r in SweepStore(store).records()}


def test_sweep_killed_mid_way_resumes_to_the_serial_result(tmp_path, spec_file):
    store = str(tmp_path / "store")
    spec = load_spec(spec_file)
    ids = {r.run_id for r in spec.runs()}
    proc = subprocess.Popen([sys.executable, "-m", "flagella_gym.cli", "sweep", spec_file,
                             "--out", store, "--workers", "2", "--no-progress"],
                            start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline and len(SweepStore(store).done_ids()) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the client and every Dask worker
    proc.wait()
    partial = SweepStore(store).done_ids()
    assert 2 <= len(partial) < len(ids), "the kill should land mid-way"
    before = {i: os.path.getmtime(SweepStore(store).file("record", i)) for i in partial}
    report = run_sweep(spec, store, workers=2, progress=False, log=lambda *_: None)
    assert report["already_done"] == len(partial)            # finished runs kept ...
    assert report["computed"] == len(ids) - len(partial)     # ... and not recomputed
    assert all(os.path.getmtime(SweepStore(store).file("record", i)) == t
               for i, t in before.items())
    records = _records(store)
    assert set(records) == ids and len(os.listdir(os.path.join(store, "records"))) == len(ids)
    assert not [f for _, _, fs in os.walk(store) for f in fs if f.startswith(".tmp-")]
    summary = SweepStore(store).summary()
    assert sorted(summary["run_id"]) == sorted(ids)
    # a serial, in-process run of the same grid gives the same results
    serial = str(tmp_path / "serial")
    for run in spec.runs():
        record = execute(run, serial)
        got = records[run.run_id]
        assert got["status"] == record["status"] == "completed"
        assert json.dumps(got["measures"], sort_keys=True) == \
            json.dumps(json.loads(json.dumps(record["measures"])), sort_keys=True)
        np.testing.assert_array_equal(SweepStore(store).mode(run.run_id)["mode"],
                                      SweepStore(serial).mode(run.run_id)["mode"])


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    from flagella_gym.sweeps.dask_driver import run_runs
    good = Run("rd", {"mu": 100.0, "mu_a": 2000.0, "eta": 0.34, "zeta": 0.6}, 5.0, 21, 1e-6,
               0.05, "mode")
    bad = Run("rd", {"mu": 100.0, "mu_a": 2000.0, "eta": 1.5, "zeta": 0.6}, 5.0, 21, 1e-6,
              0.05, "mode")
    report = run_runs([bad, good], str(tmp_path / "s"), workers=1, progress=False,
                      log=lambda *_: None)
    records = _records(str(tmp_path / "s"))
    assert report["failed"] == 1 and report["completed"] == 1
    assert records[good.run_id]["status"] == "completed"
    assert records[bad.run_id]["status"] == "failed"
    assert "eta must be a finite number in (0, 1)" in records[bad.run_id]["failure_reason"]


def test_beat_plane_projection_recovers_a_tilted_planar_beat():
    s = np.linspace(0.0, 1.0, 60)
    t = np.arange(200) / 90.0
    psi = 0.5 * np.sin(2 * np.pi * 10.0 * t[:, None] - 6.0 * s[None, :])
    x, y = head_frame_centreline(psi, s)
    rot = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    points = np.stack([x, y, np.zeros_like(x)], -1) @ rot.T   # beat plane tilted in 3D
    recovered = centreline_angles(beat_plane_projection(points), m=60)
    # up to the plane's orientation: the same angles or their mirror, plus a constant
    err = min(np.ptp(recovered - psi), np.ptp(recovered + psi))
    assert err < 0.1


@pytest.fixture(scope="module")
def fit_store(tmp_path_factory):
    store = str(tmp_path_factory.mktemp("fit") / "store")
    spec = load_spec_text(SPEC_TOML, tmp_path_factory.mktemp("spec"))
    run_sweep(spec, store, workers=2, progress=False, log=lambda *_: None)
    return store


def load_spec_text(text, folder):
    path = folder / "spec.toml"
    path.write_text(text)
    return load_spec(str(path))


def _noisy_waveform(mu_a, zeta, seed=1):
    """The RD beat at (μ 100, μa, η 0.34, ζ), second half of 30 τ, with 0.05 rad noise."""
    ds = simulate_rd(MotorParams(mu=100.0, mu_a=mu_a, eta=0.34, zeta=zeta), 30.0,
                     options=SolverOptions(points=31), save_every=0.02)
    psi = ds["gamma"].values[ds.sizes["time"] // 2:]
    return psi + np.random.default_rng(seed).normal(0.0, 0.05, psi.shape)


def test_fit_finds_the_grid_neighbours_of_an_off_grid_beat_and_refinement_moves_toward_it(
        tmp_path, fit_store):
    """Truth (μa 2300, ζ 0.5) lies between grid points: the grid fit picks a neighbour, and
    Nelder–Mead from there ends closer to the truth than the grid point, with a higher R²."""
    truth = {"mu_a": 2300.0, "zeta": 0.5}
    data_path = str(tmp_path / "beat.npz")
    np.savez(data_path, psi=_noisy_waveform(**truth), dt=0.02)
    data = load_mode(data_path)
    grid = fit(data, SweepStore(fit_store), log=lambda *_: None)
    assert grid.params["mu_a"] in (2000.0, 2500.0) and grid.params["zeta"] in (0.4, 0.6)
    assert abs(grid.tau_seconds - 1.0) < 0.05   # data time is in τ here

    def distance(p):   # in grid steps (μa 500, ζ 0.2)
        return math.hypot((p["mu_a"] - truth["mu_a"]) / 500.0, (p["zeta"] - truth["zeta"]) / 0.2)
    refined = fit(data, SweepStore(fit_store), refine_fit=True, max_evaluations=16,
                  log=lambda *_: None)
    assert refined.evaluations >= 4
    assert refined.r2 > grid.r2 + 1e-4
    assert distance(refined.params) < 0.6 * distance(grid.params)


def test_csv_and_mat_waveforms_fit_like_the_npz(tmp_path, fit_store):
    """The same beat as NPZ (ψ, dt), CSV (time, ψ along s) and MAT (3D centrelines X, Y, Z in
    a tilted beat plane, (points, frames)): each fits to the same grid point."""
    from scipy.io import savemat

    psi = _noisy_waveform(2500.0, 0.4, seed=2)
    t = 0.02 * np.arange(len(psi))
    np.savez(tmp_path / "beat.npz", psi=psi, dt=0.02)
    np.savetxt(tmp_path / "beat.csv", np.c_[t, psi], delimiter=",",
               header="time," + ",".join(f"s{k}" for k in range(psi.shape[1])), comments="")
    x, y = head_frame_centreline(psi, np.linspace(0.0, 1.0, psi.shape[1]))
    rot = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]
    xyz = np.stack([x, y, np.zeros_like(x)], -1) @ rot.T                 # (frames, points, 3)
    savemat(tmp_path / "beat.mat", {k: xyz[..., i].T for i, k in enumerate("XYZ")})
    fits = {ext: fit(load_mode(str(tmp_path / f"beat.{ext}"), fps=50.0, m=31),
                     SweepStore(fit_store), log=lambda *_: None) for ext in ("npz", "csv", "mat")}
    for ext, result in fits.items():
        assert (result.params["mu_a"], result.params["zeta"]) == (2500.0, 0.4), ext
        assert result.r2 > 0.95, ext
    assert fits["csv"].r2 == pytest.approx(fits["npz"].r2, rel=1e-9)
    # frames 0.02 s apart (dt in the NPZ and CSV, fps = 50 for the MAT) of a beat simulated
    # with frames 0.02 τ apart: τ = 1 s
    for result in fits.values():
        assert result.tau_seconds == pytest.approx(1.0, rel=1e-3)


def test_first_mode_files_load(tmp_path):
    s = np.linspace(0, 1, 11)
    mode = 0.3 * np.exp(-1j * 5 * s)
    np.savez(tmp_path / "m.npz", amplitude=np.abs(mode), phase=np.angle(mode), s=s)
    np.testing.assert_allclose(load_mode(str(tmp_path / "m.npz")).mode, mode)
    np.savetxt(tmp_path / "m.csv", np.c_[s, np.abs(mode), np.angle(mode)], delimiter=",",
               header="s,amplitude,phase", comments="")
    loaded = load_mode(str(tmp_path / "m.csv"))
    np.testing.assert_allclose(loaded.mode, mode)
    assert isinstance(loaded, ModeData)


def test_early_stop_cuts_a_converged_run_short_and_keeps_its_mode(tmp_path):
    """Opt-in early stop: a beating paper-grid run stops once its mode has converged; it is
    the 100 τ run's trajectory cut short, its mode has R² ≥ 0.999 against the 100 τ run's, and
    runs without it keep their ids (the hash of the fields they always had)."""
    import dataclasses
    import hashlib

    from flagella_gym.analysis.modes import r_squared
    from flagella_gym.analysis.summary import summarize_with_mode
    from flagella_gym.sweeps.runner import simulate_run
    params = {"mu": 100.0, "mu_a": 2000.0, "eta": 0.34, "zeta": 0.6}
    full = Run("rd", params, 100.0, 51, 1e-6, 0.01, "mode")
    stop = dataclasses.replace(full, early_stop=True)
    fields = {k: v for k, v in dataclasses.asdict(full).items() if k != "early_stop"}
    assert full.run_id == hashlib.sha256(json.dumps(fields, sort_keys=True).encode()
                                         ).hexdigest()[:16] != stop.run_id
    ds_full, ds_stop = simulate_run(full), simulate_run(stop)
    t_stop = ds_stop.attrs["early_stop_time"]
    assert 40.0 <= t_stop < 100.0 and ds_stop["time"].values[-1] == pytest.approx(t_stop)
    # the same trajectory (output times rebuilt per piece agree to rounding)
    prefix = ds_full["gamma"].sel(time=ds_stop["time"].values, method="nearest")
    np.testing.assert_allclose(ds_stop["gamma"].values, prefix.values, rtol=1e-7, atol=1e-9)
    _, fm_full = summarize_with_mode(ds_full)
    _, fm_stop = summarize_with_mode(ds_stop)
    assert r_squared(fm_full.mode, fm_stop.mode) >= 0.999
    assert fm_stop.frequency == pytest.approx(fm_full.frequency, rel=0.01)
    # and through a spec file
    spec = tmp_path / "s.toml"
    spec.write_text('model = "rd"\nt_end = 100.0\nearly_stop = true\n[grid]\nmu = [100.0]\n'
                    'mu_a = [2000.0]\neta = [0.34]\nzeta = [0.6]\n')
    assert all(r.early_stop for r in load_spec(str(spec)).runs())


def test_expected_cost_is_the_quiescent_floor_exactly_below_the_beats_onset():
    from flagella_gym.physics.stability import critical_activity
    from flagella_gym.sweeps.cost import expected_cost
    crit = critical_activity(100.0, 0.14, 0.4)   # independent: the linear-stability onset
    below, above = (Run("rd", {"mu": 100.0, "mu_a": f * crit, "eta": 0.14, "zeta": 0.4},
                        100.0, 101, 1e-6, 0.01, "mode") for f in (0.99, 1.5))
    assert expected_cost(above) > 10 * expected_cost(below)
    half = Run("rd", above.params, 50.0, 101, 1e-6, 0.01, "mode")
    assert expected_cost(half) == pytest.approx(expected_cost(above) / 2)
    bad = Run("rd", {**above.params, "eta": 1.5}, 100.0, 101, 1e-6, 0.01, "mode")
    assert expected_cost(bad) == math.inf   # unknown: scheduled first, its record says why


def test_a_sweep_starts_its_runs_costliest_first(tmp_path):
    from flagella_gym.sweeps.cost import expected_cost
    from flagella_gym.sweeps.dask_driver import run_runs
    runs = [Run("rd", {"mu": mu, "mu_a": mu_a, "eta": 0.34, "zeta": 0.6}, 2.0, 21, 1e-6, 0.05,
                "mode") for mu, mu_a in ((10.0, 100.0), (100.0, 2000.0), (10.0, 2000.0))]
    run_runs(runs, str(tmp_path / "s"), workers=1, progress=False, log=lambda *_: None)
    records = _records(str(tmp_path / "s"))
    started = sorted(runs, key=lambda r: records[r.run_id]["started"])
    assert started == sorted(runs, key=expected_cost, reverse=True)
    assert len({expected_cost(r) for r in runs}) == 3   # the order is decided by the costs
