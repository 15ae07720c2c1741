"""The benchmark reports' keys that checks read (issues 15, 16), through the commands and
functions as written, on small cases (benchmarks, not timings: no wall time is asserted)."""

import json

import numpy as np
import pytest

from flagella_gym.cli import main


def _json_report(capsys, argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_bench_fidelity_json_reports_the_worst_cases(capsys):
    """`bench fidelity --json`: the worst cases against the decoupled model, with the
    constant-control figures inside the issue's targets (2 %, R² ≥ 0.98)."""
    report = _json_report(capsys, ["bench", "fidelity", "--json", "--sequences", "1",
                                   "--duration", "20", "--chemoeh", "0"])
    for key in ("speed_rel_err", "turn_rate_err", "gamma_r2", "path_rel_err", "heading_err"):
        assert np.isfinite(report[key]), key
    assert report["speed_rel_err"] < 0.02 and report["turn_rate_err"] < 0.002
    assert report["gamma_r2"] >= 0.98
    assert report["speed_rel_err"] == max(c["speed_rel_err"] for c in report["constant"])
    assert report["path_rel_err"] >= 0.0 and report["heading_err"] >= 0.0


def test_bench_env_json_reports_the_activity_span_and_phase_rung_speeds(capsys):
    """`bench env --json` (issue 15: the activity-span speeds; issue 16: the phase rung's
    single-env and 1024-env vector speeds), a short run."""
    report = _json_report(capsys, ["bench", "env", "--json", "--steps", "4"])
    for key in ("wide_activity_steps_per_s", "default_activity_steps_per_s"):
        assert report[key] > 0
    assert report["wide_over_default"] == (report["wide_activity_steps_per_s"]
                                           / report["default_activity_steps_per_s"])
    for key in ("phase_steps_per_s", "phase_vector_steps_per_s", "recorder_speed_ratio",
                "phase_vector_recorded_steps_per_s"):
        assert np.isfinite(report[key]) and report[key] > 0, key
    assert report["phase_vector_envs"] == 1024
    assert report["phase_over_decoupled"] == (report["phase_steps_per_s"]
                                              / report["steps_per_s"]["decoupled"])


def test_bench_sweep_json_reports_worker_time_and_projection(capsys):
    report = _json_report(capsys, ["bench", "sweep", "--json", "--sample", "2"])
    assert report["completed_1_worker"] == report["completed_2_workers"] == 2
    assert report["worker_s_per_run"] > 0 and report["speedup_2_workers"] > 0
    # the paper sweep's projection: 5460 runs of that worker time on 2 workers
    assert report["projected_paper_sweep_s"] == report["projected_full_sweep_min"] * 60.0
    assert report["projected_paper_sweep_s"] >= 5460 * report["worker_s_per_run"] / 2 * 0.999
    # two runs on two workers: at most 2x, and exactly 2x only if they cost the same
    share = report["longest_run_share"]
    assert 0.5 <= share < 1.0
    assert report["speedup_bound_2_workers"] == pytest.approx(1.0 / share)
    # the runs' own span excludes the cluster's start-up, which is part of the wall time
    assert report["overhead_s_1_worker"] > 0 and report["overhead_s_2_workers"] > 0
    assert report["speedup_2_workers_runs_only"] > 0


def test_the_speedup_bound_is_set_by_the_longest_run():
    from flagella_gym.bench.sweep import speedup_bound
    assert speedup_bound([1.0, 1.0, 1.0, 1.0]) == 2.0          # even runs pack perfectly
    assert speedup_bound([17.1, 14.1]) == pytest.approx(31.2 / 17.1)
    assert speedup_bound([3.0, 1.0, 1.0, 1.0], workers=3) == 2.0
