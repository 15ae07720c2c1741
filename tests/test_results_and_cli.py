"""Output contract: netCDF layout, JSON summary, errors for bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from flagella_gym.parameters import preset
from flagella_gym.simulation.results import head_frame_centreline, load, save
from flagella_gym.simulation import simulate_rd


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "flagella_gym.cli", *args],
                          capture_output=True, text=True, timeout=600)


def test_netcdf_round_trip(tmp_path):
    ds = simulate_rd(preset("notebook", curvature=0.1), 2.0, save_every=0.1)
    path = tmp_path / "run.nc"
    save(ds, path)
    back = load(path)
    for name in ("gamma", "n_plus", "n_minus", "x", "y"):
        assert back[name].dims == ("time", "s")
        np.testing.assert_array_equal(back[name].values, ds[name].values)
    np.testing.assert_allclose(back["time"].values, np.arange(0, 2.05, 0.1), atol=1e-12)
    assert back["s"].values[0] == 0 and back["s"].values[-1] == 1
    for key, value in preset("notebook", curvature=0.1).as_dict().items():
        assert back.attrs[key] == value
    assert back.attrs["status"] == "completed"


def test_saved_file_reads_back_as_xarrays_own_writer_would_write_it(tmp_path):
    """save() writes through netCDF4, not Dataset.to_netcdf: the file must read back identical
    to the one xarray writes (values, dims, coordinates, attributes of every variable)."""
    import xarray as xr
    ds = simulate_rd(preset("notebook", curvature=0.1), 1.0, save_every=0.1)
    ds["time"].attrs["units"] = "tau"
    save(ds, tmp_path / "ours.nc")
    ds.to_netcdf(tmp_path / "xarray.nc")
    ours = load(tmp_path / "ours.nc")
    assert ours.identical(load(tmp_path / "xarray.nc"))
    assert ours.identical(ds)
    with xr.open_dataset(tmp_path / "ours.nc") as raw:   # compressed, as save() promises
        assert raw["gamma"].encoding["zlib"] and raw["gamma"].encoding["complevel"] == 1


def test_centreline_is_scipys_cumulative_trapezoid_to_the_last_bit():
    """head_frame_centreline avoids importing scipy.integrate; the sums must be the same."""
    from scipy.integrate import cumulative_trapezoid
    rng = np.random.default_rng(3)
    s = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 40)), [1.0]])
    gamma = rng.normal(size=(5, s.size))
    x, y = head_frame_centreline(gamma, s)
    assert np.array_equal(x, cumulative_trapezoid(np.cos(gamma), s, axis=-1, initial=0.0))
    assert np.array_equal(y, cumulative_trapezoid(np.sin(gamma), s, axis=-1, initial=0.0))


def test_centreline_has_unit_speed():
    s = np.linspace(0, 1, 401)
    gamma = 0.8 * np.sin(3 * s)[None, :]
    x, y = head_frame_centreline(gamma, s)
    speed = np.hypot(np.diff(x[0]), np.diff(y[0])) / np.diff(s)
    assert speed == pytest.approx(np.ones(400), abs=1e-4)
    assert (x[0, 0], y[0, 0]) == (0.0, 0.0)


def test_simulate_command_writes_contract_file(tmp_path):
    out = tmp_path / "rd.nc"
    proc = _cli("simulate", "rd", "--mu", "100", "--mu-a", "2500", "--eta", "0.14",
                "--zeta", "0.3", "--t-end", "20", "--save-every", "0.02", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["status"] == "completed"
    assert summary["wave_direction"] == "base_to_tip"
    assert summary["solver"]["steps"] > 0
    ds = load(out)
    assert ds.attrs["mu_a"] == 2500.0 and ds.attrs["zeta"] == 0.3
    assert ds["time"].values[1] == pytest.approx(0.02)


def test_bad_input_names_parameter_and_range():
    proc = _cli("simulate", "rd", "--eta", "1.5", "--t-end", "1")
    assert proc.returncode == 2
    assert "eta must be a finite number in (0, 1)" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("model", ["chemoeh", "decoupled"])
def test_swimmer_simulate_command_contract(tmp_path, model):
    out = tmp_path / f"{model}.nc"
    proc = _cli("simulate", model, "--sp", "1.5", "--t-end", "4", "--save-every", "0.05",
                "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["status"] == "completed" and "swimming" in summary
    ds = load(out)
    for name in ["gamma", "n_plus", "n_minus", "theta"] + (["N", "T"] if model == "chemoeh" else []):
        assert ds[name].dims == ("time", "s")
    for name in ("x0", "y0"):
        assert ds[name].dims == ("time",)
    assert ds.attrs["sp"] == 1.5
    for key in ("head_major", "head_minor", "flagellum_radius"):
        assert key in ds.attrs
    # θ(0) is the head angle; the lab-frame centreline starts at the base point
    np.testing.assert_allclose(ds["x"].values[:, 0], ds["x0"].values, atol=1e-12)


def test_swimmer_bad_input_names_parameter():
    proc = _cli("simulate", "chemoeh", "--sp", "-1", "--t-end", "1")
    assert proc.returncode == 2 and "sp must be a finite number in (0, inf)" in proc.stderr


def test_bad_input_files_give_one_line_naming_the_file(tmp_path, capsys):
    """Missing file, junk file, broken TOML, a file where a store goes, a missing store: exit
    status 2 and one line on stderr that names the file, no traceback."""
    from flagella_gym.cli import main
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x00junk, not an archive")
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, psi=np.array([object()], dtype=object))
    broken = tmp_path / "broken.toml"
    broken.write_text("model = [\n")
    cases = [(["plot", str(tmp_path / "missing.nc"), "--out", str(tmp_path / "x.png")],
              "missing.nc"),
             (["plot", str(junk), "--out", str(tmp_path / "x.png")], "junk.npz"),
             (["fit", str(junk), "--model", "linear-sliding", "--json"], "junk.npz"),
             (["fit", str(pickled), "--model", "linear-sliding", "--json"], "pickled.npz"),
             (["sweep", str(broken), "--out", str(tmp_path / "st")], "broken.toml"),
             (["sweep", "paper-mu10", "--out", str(junk)], "junk.npz"),
             (["fit", str(pickled), "--sweep", str(tmp_path / "no-store")], "no-store")]
    for argv, name in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("flagella-gym: error:"), (argv, err)
        assert name in err[0] and "Traceback" not in err[0], (argv, err)


def test_each_command_parser_builds_only_its_arguments_and_keeps_its_handler():
    """build_parser(name), as main builds it, gives every leaf of that command a handler and
    parses the same flags as the full parser."""
    import argparse

    from flagella_gym.cli import COMMANDS, _command_in, build_parser

    def leaves(parser: argparse.ArgumentParser, path: tuple = ()):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            yield path, parser
        for action in subs:
            for name, child in action.choices.items():
                yield from leaves(child, path + (name,))

    full = dict(leaves(build_parser()))
    for name, _, _ in COMMANDS:
        own = {p: q for p, q in leaves(build_parser(name)) if p[0] == name}
        assert own.keys() == {p for p in full if p[0] == name}, name
        for path, parser in own.items():
            assert callable(parser.get_default("func")), path
            assert ({a.dest for a in parser._actions}
                    == {a.dest for a in full[path]._actions}), path
    assert _command_in(["--help"]) == "" and _command_in(["bench", "swimmer"]) == "bench"


def test_top_level_help_imports_no_model_numba_or_xarray():
    """`flagella-gym --help` lists the commands without importing what only running one
    needs (the command line's start-up; `bench cli` times it)."""
    code = ("import sys\nfrom flagella_gym.cli import main\ntry:\n    main(['--help'])\n"
            "except SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numba', 'xarray', 'flagella_gym.models', 'scipy') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
