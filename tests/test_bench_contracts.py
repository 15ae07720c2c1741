"""The benchmark reports' keys that checks read (issues 15, 16), through the commands and
functions as written, on small cases (benchmarks, not timings: no wall time is asserted)."""

import json

import numpy as np

from flagella_gym.cli import main


def test_bench_fidelity_json_reports_the_worst_cases(capsys):
    """`bench fidelity --json`: the worst cases against the decoupled model, with the
    constant-control figures inside the issue's targets (2 %, R² ≥ 0.98)."""
    assert main(["bench", "fidelity", "--json", "--sequences", "1", "--duration", "20",
                 "--chemoeh", "0"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("speed_rel_err", "turn_rate_err", "gamma_r2", "path_rel_err", "heading_err"):
        assert np.isfinite(report[key]), key
    assert report["speed_rel_err"] < 0.02 and report["turn_rate_err"] < 0.002
    assert report["gamma_r2"] >= 0.98
    assert report["speed_rel_err"] == max(c["speed_rel_err"] for c in report["constant"])
    assert report["path_rel_err"] >= 0.0 and report["heading_err"] >= 0.0


def test_bench_env_reports_the_activity_span_speeds():
    from flagella_gym.bench.env import activity_spans
    report = activity_spans(steps=4, log=lambda *_: None)
    for key in ("wide_activity_steps_per_s", "default_activity_steps_per_s"):
        assert report[key] > 0
    assert report["wide_over_default"] == (report["wide_activity_steps_per_s"]
                                           / report["default_activity_steps_per_s"])


def test_bench_sweep_reports_worker_time_and_projection():
    from flagella_gym.bench.sweep import run_sweep_bench
    report = run_sweep_bench(sample=2, log=lambda *_: None)
    assert report["completed_1_worker"] == report["completed_2_workers"] == 2
    assert report["worker_s_per_run"] > 0 and report["speedup_2_workers"] > 0
    # the paper sweep's projection: 5460 runs of that worker time on 2 workers
    assert report["projected_paper_sweep_s"] == report["projected_full_sweep_min"] * 60.0
    assert report["projected_paper_sweep_s"] >= 5460 * report["worker_s_per_run"] / 2 * 0.999
