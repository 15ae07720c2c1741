"""Sweeps on a real Dask deployment: `dask scheduler` and two `dask worker` processes on
localhost, `sweep --scheduler`, one worker killed mid-run."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import flagella_gym
from flagella_gym.sweeps import SweepStore, load_spec
from flagella_gym.sweeps.runner import execute

REPO = os.path.dirname(os.path.dirname(os.path.abspath(flagella_gym.__file__)))
DASK = os.path.join(os.path.dirname(sys.executable), "dask")
# 16 runs of about half a second each: long enough for the kill to land mid-sweep.
SPEC_TOML = """
model = "rd"
t_end = 20.0
points = 101
save_every = 0.02
[grid]
mu = [100.0]
mu_a = [1500.0, 2000.0, 2500.0, 3000.0]
eta = [0.24, 0.34]
zeta = [0.4, 0.6]
"""


def _env() -> dict:
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "OMP_NUM_THREADS": "1",
            "PYTHONPATH": REPO + (os.pathsep + path if path else "")}


def _start(argv: list[str], log) -> subprocess.Popen:
    # own session: killing the group takes a worker's nanny and its worker process together
    return subprocess.Popen(argv, env=_env(), cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two single-threaded workers on 127.0.0.1 (ports chosen by the OS);
    yields (address, [worker processes]); every process is killed at the end, pass or fail."""
    from distributed import Client
    procs = []
    log = open(tmp_path / "cluster.log", "w")
    try:
        scheduler_file = tmp_path / "scheduler.json"
        procs.append(_start([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                             "--no-dashboard", "--scheduler-file", str(scheduler_file),
                             "--idle-timeout", "600"], log))
        deadline = time.time() + 60
        while not scheduler_file.exists() and time.time() < deadline:
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [_start([DASK, "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                           "--nworkers", "1", "--no-dashboard", "--death-timeout", "60",
                           "--name", f"worker-{i}", "--local-directory",
                           str(tmp_path / f"worker-{i}")], log) for i in range(2)]
        procs += workers
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=90)
        yield address, workers
    finally:
        for proc in reversed(procs):
            _stop(proc)
        log.close()


def test_sweep_on_an_external_scheduler_survives_a_killed_worker(tmp_path, cluster):
    address, workers = cluster
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC_TOML)
    spec = load_spec(str(spec_file))
    ids = {r.run_id for r in spec.runs()}
    store = str(tmp_path / "store")
    sweep = subprocess.Popen([sys.executable, "-m", "flagella_gym.cli", "sweep", str(spec_file),
                              "--out", store, "--scheduler", address, "--no-progress"],
                             env=_env(), cwd=REPO, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(SweepStore(store).done_ids()) < 3:
            time.sleep(0.05)
        # SIGKILL nanny and worker mid-sweep: with runs still queued each worker is processing
        # one, so the killed worker's run is lost with it and must be rescheduled on the other
        _stop(workers[0])
        at_kill = len(SweepStore(store).done_ids())
        out, err = sweep.communicate(timeout=240)
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
    assert 3 <= at_kill < len(ids), "the kill should land mid-sweep"
    assert sweep.returncode == 0, err
    report = json.loads(out.strip().splitlines()[-1])
    assert report["runs"] == report["computed"] == report["completed"] == len(ids)
    assert report["failed"] == 0
    # every run recorded exactly once, completed, no half-written file left behind
    records = {r["run_id"]: r for r in SweepStore(store).records()}
    assert set(records) == ids and len(os.listdir(os.path.join(store, "records"))) == len(ids)
    assert all(r["status"] == "completed" for r in records.values())
    assert not [f for _, _, fs in os.walk(store) for f in fs if f.startswith(".tmp-")]
    # results identical to a serial, in-process run of the same grid
    serial = str(tmp_path / "serial")
    for run in spec.runs():
        expected = execute(run, serial)
        got = records[run.run_id]
        assert json.dumps(got["measures"], sort_keys=True) == \
            json.dumps(json.loads(json.dumps(expected["measures"])), sort_keys=True)
        np.testing.assert_array_equal(SweepStore(store).mode(run.run_id)["mode"],
                                      SweepStore(serial).mode(run.run_id)["mode"])
