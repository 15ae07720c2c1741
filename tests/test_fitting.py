"""Fitting measured beats: the `fit` contract (--json, complex-mode NPZ), batch fits with mean ± sd,
several sweep stores, and the RD-vs-linear-response comparison."""

import json
import math
import os

import numpy as np
import pytest

from flagella_gym.analysis.waveforms import load_mode
from flagella_gym.cli import main
from flagella_gym.fitting.linear_response import linear_mode
from flagella_gym.parameters import MotorParams
from flagella_gym.simulation import SolverOptions, simulate_rd
from flagella_gym.sweeps import SweepSpec, SweepStore
from flagella_gym.sweeps.runner import execute

#: the tests sharing this module's fixtures run on one xdist worker (./run test)
pytestmark = pytest.mark.xdist_group("fitting")

# Two stores at the paper's two shear stiffnesses; 100 τ at 31 points gives > 13 periods.
SPEC_MU10 = SweepSpec("rd", 100.0, {"mu": (10.0,), "mu_a": (1000.0, 1600.0),
                                    "eta": (0.1, 0.3), "zeta": (0.6, 1.0)},
                      points=31, save_every=0.02)
SPEC_MU100 = SweepSpec("rd", 100.0, {"mu": (100.0,), "mu_a": (2000.0, 3000.0),
                                     "eta": (0.34,), "zeta": (0.6,)},
                       points=31, save_every=0.02)
# Cells: (μ, μa, η, ζ) at grid points of both stores.
TRUTHS = [(10.0, 1600.0, 0.1, 0.6), (10.0, 1000.0, 0.3, 1.0), (100.0, 3000.0, 0.34, 0.6)]


def _store(path, spec):
    store = SweepStore(str(path))
    for run in spec.runs():
        store.write_record(execute(run, store.path))
    return store.path


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    base = tmp_path_factory.mktemp("fit-stores")
    return _store(base / "mu10", SPEC_MU10), _store(base / "mu100", SPEC_MU100)


@pytest.fixture(scope="module")
def cells(tmp_path_factory):
    """Noisy model waveforms (NPZ psi + dt, time in τ) at the grid points of TRUTHS."""
    folder = tmp_path_factory.mktemp("cells")
    rng = np.random.default_rng(7)
    for i, (mu, mu_a, eta, zeta) in enumerate(TRUTHS):
        ds = simulate_rd(MotorParams(mu=mu, mu_a=mu_a, eta=eta, zeta=zeta), 100.0,
                         options=SolverOptions(points=31), save_every=0.02)
        psi = ds["gamma"].values[ds.sizes["time"] // 2:]
        assert np.ptp(psi[:, -1]) > 1.0, "large-amplitude beats (tip swings over 1 rad)"
        np.savez(folder / f"cell{i}.npz", psi=psi + rng.normal(0.0, 0.05, psi.shape), dt=0.02)
    return str(folder)


def _json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out.strip().splitlines()
    return code, json.loads(out[-1])


def _epsilon(mu, mu_a, eta, zeta, f_star=2.0):
    """ε = μa/μa_crit − 1 from docs/model.md's linear stability formulas."""
    ratio = eta + (1 - eta) * math.exp(f_star)            # τ/τ̄
    n0 = eta / ratio
    omega0_sq = (1 - n0) * f_star - 1
    crit = (math.pi ** 2 + 4 * mu) / (8 * n0 * zeta * ratio * omega0_sq)
    return mu_a / crit - 1


def test_fit_json_reads_a_complex_mode_npz(tmp_path, stores, capsys):
    # The contract's first-mode layout: complex `mode`, `s`, `omega` (rad/s).  A stored grid
    # mode, phase-shifted, is the data: the fit must find that point with R² = 1.
    store = SweepStore(stores[0])
    record = next(r for r in store.records()
                  if (r["mu_a"], r["eta"], r["zeta"]) == (1600.0, 0.3, 0.6))
    m = store.mode(record["run_id"])
    path = tmp_path / "first-mode.npz"
    np.savez(path, mode=m["mode"] * np.exp(1.3j), s=m["s"], omega=2 * np.pi * 50.0)
    code, out = _json(capsys, ["fit", str(path), "--sweep", stores[0], "--json"])
    assert code == 0
    assert (out["mu"], out["mu_a"], out["eta"], out["zeta"]) == (10.0, 1600.0, 0.3, 0.6)
    assert out["r2"] == pytest.approx(1.0, abs=1e-9)
    assert out["epsilon"] == pytest.approx(_epsilon(10.0, 1600.0, 0.3, 0.6), rel=1e-9)
    assert out["params"] == {"mu": 10.0, "mu_a": 1600.0, "eta": 0.3, "zeta": 0.6}
    # τ = ω_model / ω_data (s): the model's ω in 1/τ over 2π·50 Hz
    assert out["tau_seconds"] == pytest.approx(float(m["omega"]) / (2 * np.pi * 50.0))


def test_batch_fit_recovers_each_cell_and_reports_numpys_mean_and_sd(stores, cells, capsys,
                                                                      tmp_path):
    files = sorted(os.path.join(cells, f) for f in os.listdir(cells))
    argv = ["fit", *files, "--sweep", stores[0], "--sweep", stores[1], "--json",
            "--csv", str(tmp_path / "cells.csv"), "--plot", str(tmp_path / "cells.png")]
    code, out = _json(capsys, argv)
    assert code == 0 and out["n"] == len(TRUTHS)
    for cell, truth in zip(out["cells"], TRUTHS):
        assert os.path.basename(cell["file"]) in {os.path.basename(f) for f in files}
        # the best over both stores is the cell's own grid point, μ included
        assert (cell["mu"], cell["mu_a"], cell["eta"], cell["zeta"]) == truth
        assert cell["r2"] > 0.97
        assert cell["epsilon"] == pytest.approx(_epsilon(*truth), rel=1e-9)
    for key in ("r2", "mu", "mu_a", "eta", "zeta", "epsilon"):
        values = np.array([c[key] for c in out["cells"]])
        assert out["mean"][key] == pytest.approx(np.mean(values), rel=1e-12)
        assert out["sd"][key] == pytest.approx(np.std(values, ddof=1), rel=1e-12)
    lines = (tmp_path / "cells.csv").read_text().splitlines()
    assert len(lines) == 1 + len(TRUTHS) and "mu_a" in lines[0].split(",")
    assert os.path.getsize(tmp_path / "cells.png") > 10_000
    # a folder is the same set of cells
    code, folder = _json(capsys, ["fit", cells, "--sweep", stores[0], "--sweep", stores[1],
                                  "--json"])
    assert [c["r2"] for c in folder["cells"]] == [c["r2"] for c in out["cells"]]


def test_refinement_is_bounded_and_never_worse_than_the_grid(stores, cells, capsys):
    path = os.path.join(cells, "cell1.npz")
    _, grid = _json(capsys, ["fit", path, "--sweep", stores[0], "--json"])
    _, refined = _json(capsys, ["fit", path, "--sweep", stores[0], "--refine",
                                "--max-evaluations", "3", "--json"])
    assert refined["refined"] and 1 <= refined["evaluations"] <= 3
    assert refined["r2"] >= grid["r2"]


def test_rd_beats_both_linear_models_on_rd_generated_beats(stores, cells, capsys):
    code, table = _json(capsys, ["compare", cells, "--sweep", stores[0], "--sweep", stores[1],
                                 "--json"])
    assert code == 0
    assert set(table["models"]) == {"rd", "linear-sliding", "linear-curvature"}
    for row in table["cells"]:
        assert row["rd"] > row["linear-sliding"] and row["rd"] > row["linear-curvature"]
    rd = table["models"]["rd"]
    r2s = [row["rd"] for row in table["cells"]]
    assert rd["mean_r2"] == pytest.approx(np.mean(r2s)) and rd["n"] == len(TRUTHS)
    assert rd["sd_r2"] == pytest.approx(np.std(r2s, ddof=1))


def test_linear_fit_needs_no_sweep(cells, capsys):
    path = os.path.join(cells, "cell0.npz")
    code, out = _json(capsys, ["fit", path, "--model", "linear-sliding", "--json"])
    assert code == 0
    assert 0.0 < out["r2"] <= 1.0 and out["mu"] is None and out["mu_a"] is None
    assert out["omega_bar_source"] == "fitted"      # a waveform in τ fixes no ω̄
    assert out["chi_real"] <= 0 and out["chi_imag"] <= 0          # active sliding response
    assert out["chi_b_real"] >= 0 and out["chi_b_imag"] >= 0      # passive base


@pytest.mark.parametrize("argv, message", [
    (["fit", "missing.npz", "--sweep", "."], "DATA: no such file or folder 'missing.npz'"),
    (["fit", "{cell}", "--json"], "sweep: --sweep STORE is required for --model rd"),
    (["fit", "{cell}", "--sweep", "nowhere"], "sweep: no sweep store at 'nowhere'"),
    (["fit", "{cell}", "--model", "linear-curvature", "--omega-bar", "-1"],
     "omega-bar must be a finite number in (0, inf)"),
])
def test_bad_fit_input_is_one_line_and_exit_2(argv, message, cells, capsys):
    argv = [a.replace("{cell}", os.path.join(cells, "cell0.npz")) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_a_waveform_is_fitted_relative_to_its_base(tmp_path):
    # The paper's γ_exp = θ − θ(s₀): a rotation of the whole cell, θ(0, t) = 0.3 sin(2ωt), must
    # not change the mode; the mode of 0.4 cos(ωt − 5s) − 0.4 cos(ωt) is 0.2 (e^{−5is} − 1).
    s = np.linspace(0.0, 1.0, 41)
    t = np.arange(4000) * 0.01
    omega = 2 * np.pi * 1.3
    beat = 0.4 * np.cos(omega * t[:, None] - 5.0 * s)
    np.savez(tmp_path / "w.npz", psi=beat + 0.3 * np.sin(2 * omega * t)[:, None], dt=0.01)
    data = load_mode(str(tmp_path / "w.npz"))
    assert abs(data.mode[0]) < 1e-12
    np.testing.assert_allclose(np.abs(data.mode), np.abs(0.2 * (np.exp(-5j * s) - 1)),
                               atol=2e-3)
    assert data.omega == pytest.approx(omega, rel=1e-3)


def test_linear_fit_of_first_mode_files_with_their_omega_bar(tmp_path, capsys):
    # Two first-mode NPZ (complex `mode`, `omega_bar`) made by the sliding-control model at the
    # article's wild-type χ = −12.5 − 1.13i (mbo2-like ω̄ = 10.65) and at −20 − 2i: fitted back
    # through the CLI with ω̄ taken from the files, each χ recovered, mean ± sd over both.
    s = np.linspace(0.0, 1.0, 101)
    truths = [-12.5 - 1.13j, -20.0 - 2.0j]
    paths = []
    for i, chi in enumerate(truths):
        mode = linear_mode(chi, 0.0, 10.65, s)
        assert mode.chi_b.real > 0 and mode.chi_b.imag > 0     # passive base: a valid mode
        paths.append(str(tmp_path / f"m{i}.npz"))
        np.savez(paths[-1], mode=0.3j * mode.relative, s=s, omega_bar=10.65)
    code, out = _json(capsys, ["fit", *paths, "--model", "linear-sliding", "--json"])
    assert code == 0 and out["n"] == 2
    for cell, chi in zip(out["cells"], truths):
        assert cell["omega_bar_source"] == "data" and cell["omega_bar"] == 10.65
        assert cell["r2"] > 0.999 and cell["mu"] is None
        assert abs(complex(cell["chi_real"], cell["chi_imag"]) - chi) < 0.05
    r2 = [c["r2"] for c in out["cells"]]
    assert out["mean"]["r2"] == pytest.approx(np.mean(r2))
    assert out["sd"]["r2"] == pytest.approx(np.std(r2, ddof=1))
    assert out["mean"]["mu_a"] is None and out["sd"]["mu_a"] is None
