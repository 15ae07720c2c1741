"""The benchmark reports' keys that checks read, through the commands and functions as
written, on small cases (benchmarks, not timings: no wall time is asserted); the benchmarks
page written from the saved reports."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from flagella_gym.cli import main


def _json_report(capsys, argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_bench_fidelity_json_reports_the_worst_cases(capsys, tmp_path):
    """`bench fidelity --json`: the worst cases against the decoupled model, with the
    constant-control figures inside their targets (2 %, R² ≥ 0.98); ``--save`` keeps the
    same report with what it was measured on."""
    report = _json_report(capsys, ["bench", "fidelity", "--json", "--sequences", "1",
                                   "--duration", "20", "--chemoeh", "0",
                                   "--save", str(tmp_path)])
    saved = json.loads((tmp_path / "fidelity.json").read_text())
    assert saved["bench"] == "fidelity"
    assert json.dumps(saved["report"], sort_keys=True) == json.dumps(report, sort_keys=True)
    assert saved["measured_on"]["cores"] == os.cpu_count()
    assert saved["measured_on"]["command"].startswith("flagella-gym bench fidelity")
    for key in ("speed_rel_err", "turn_rate_err", "gamma_r2", "path_rel_err", "heading_err"):
        assert np.isfinite(report[key]), key
    assert report["speed_rel_err"] < 0.02 and report["turn_rate_err"] < 0.002
    assert report["gamma_r2"] >= 0.98
    assert report["speed_rel_err"] == max(c["speed_rel_err"] for c in report["constant"])
    assert report["path_rel_err"] >= 0.0 and report["heading_err"] >= 0.0
    # the distribution keys, recomputed from the report's own per-sequence figures
    paths, headings = report["sequences"]["path_rel_err"], report["sequences"]["heading_err"]
    assert report["median_path_rel_err"] == pytest.approx(np.median(paths), rel=1e-12)
    assert report["median_heading_err"] == pytest.approx(np.median(headings), rel=1e-12)
    assert report["p90_path_rel_err"] == pytest.approx(np.quantile(paths, 0.9), rel=1e-12)
    assert report["p90_heading_err"] == pytest.approx(np.quantile(headings, 0.9), rel=1e-12)
    st = report["statistics"]
    for key, stem in (("path_length_rel_err", "path_length"),
                      ("net_displacement_rel_err", "displacement"),
                      ("rms_turn_rate_rel_err", "rms_turn_rate")):
        assert report[key] == pytest.approx(st[f"{stem}_phase"] / st[f"{stem}_ref"] - 1,
                                            rel=1e-9, abs=1e-12), key
    # 20 τ of one sequence is one 20 τ heading window: no spread to compare, the key is null
    assert st["turn_sd_ref"] == 0.0 and report["heading_sd_rel_err"] is None
    assert st["path_length_ref"] == pytest.approx(report["sequences"]["path_length_mean"])


def test_motion_statistics_of_one_window_report_no_relative_error():
    """A run with one heading window in all has no spread to compare: the relative error is
    None (the page prints –), never a ZeroDivisionError or a NaN; the others are computed.
    Poses by hand: 2 τ holds over 20 τ (one 20 τ window), straight paths of 1 and 0.8 L."""
    from flagella_gym.bench.fidelity import distribution_report, motion_statistics

    def path(length: float, turn: float) -> dict:
        poses = np.zeros((11, 3))
        poses[:, 0] = np.linspace(0.0, length, 11)
        poses[:, 2] = np.linspace(0.0, turn, 11)
        return {"poses": poses, "heads": poses[:, :2]}
    seq = [{"ref": path(1.0, 0.5), "phase": path(0.8, 0.25), "path_rel_err": 0.1,
            "heading_err": 0.25}]
    st = motion_statistics(seq, hold=2.0, window=20.0)
    assert st["turn_sd_ref"] == 0.0                      # one window: no spread
    out = distribution_report(seq, st)
    assert out["heading_sd_rel_err"] is None
    assert out["path_length_rel_err"] == pytest.approx(-0.2)
    assert out["net_displacement_rel_err"] == pytest.approx(-0.2)
    assert out["rms_turn_rate_rel_err"] == pytest.approx(-0.5)    # 0.025 against 0.05 rad/τ
    assert out["median_path_rel_err"] == 0.1 and out["p90_heading_err"] == 0.25


def test_bench_env_json_reports_the_activity_span_and_phase_rung_speeds(capsys):
    """`bench env --json`: the activity-span speeds, the phase rung's single-env and 1024-env
    vector speeds, a short run."""
    report = _json_report(capsys, ["bench", "env", "--json", "--steps", "4", "--repeats", "2"])
    for model in ("decoupled", "chemoeh"):      # medians of the interleaved rounds' ratios
        rounds = report["rounds_s"][model]
        ratios = np.divide(rounds["env"], rounds["raw"])
        assert len(ratios) == report["repeats"] == 2
        assert report["env_over_raw"][model] == pytest.approx(np.median(ratios), rel=1e-12)
        assert report["env_over_raw_spread"][model] == pytest.approx(np.ptp(ratios), rel=1e-12)
        assert report["episode_steps"][model] == 4     # no episode ends in 4 steps
        assert report["steps_per_s"][model] == pytest.approx(np.median(4 / np.array(
            rounds["env"])), rel=1e-12)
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
    # the rung the README recommends for training: the surrogate's fast_* keys
    assert report["fast_rung"] == "surrogate" and report["fast_vector_envs"] == 1024
    for key in ("fast_steps_per_s", "fast_vector_steps_per_s"):
        assert np.isfinite(report[key]) and report[key] > 0, key
    assert report["fast_vector_over_decoupled"] == (report["fast_vector_steps_per_s"]
                                                    / report["steps_per_s"]["decoupled"])


def test_bench_swimmer_json_reports_medians_of_interleaved_rounds(capsys):
    """`bench swimmer --json`: each ratio the median of the per-round ratios, its spread
    max − min, τ/s the median over the rounds (a short run, three rounds)."""
    report = _json_report(capsys, ["bench", "swimmer", "--json", "--t-end", "1",
                                   "--repeats", "3"])
    walls = {m: np.array(report["rounds_s"][m]) for m in ("rd", "chemoeh", "decoupled")}
    assert report["repeats"] == 3 and all(len(w) == 3 for w in walls.values())
    assert report["warmup_rounds"] >= 1          # run, not timed
    for model in ("chemoeh", "decoupled"):
        ratios = walls[model] / walls["rd"]
        assert report[f"{model}_over_rd"] == pytest.approx(np.median(ratios), rel=1e-12)
        assert report[f"{model}_over_rd_spread"] == pytest.approx(np.ptp(ratios), rel=1e-12)
    for model, w in walls.items():
        assert report[f"{model}_tau_per_s"] == pytest.approx(np.median(1.0 / w), rel=1e-12)
    assert report["chemoeh_head_velocity"] > 0.0


def test_interleaved_rounds_come_after_untimed_warmup_rounds_in_order():
    """The warm-up rounds run every case in order and are dropped; the timed rounds keep the
    order A, B, A, B; a negative warm-up is refused by name."""
    from flagella_gym.bench.repeats import interleaved
    calls: list[str] = []

    def case(name):
        return lambda: calls.append(name) or float(len(calls))
    out = interleaved({"a": case("a"), "b": case("b")}, repeats=2, warmup=1)
    assert calls == ["a", "b"] * 3
    assert out == {"a": [3.0, 5.0], "b": [4.0, 6.0]}
    with pytest.raises(ValueError, match=r"warmup must be an integer in \[0, inf\)"):
        interleaved({"a": case("a")}, repeats=1, warmup=-1)


def test_sliced_rounds_alternate_the_cases_slice_by_slice_and_sum_them():
    """interleaved_slices: within a round the cases advance one slice each in turn (a case
    that has finished drops out), a case's measurement is the sum of its slices, and warm-up
    rounds are run and dropped."""
    from flagella_gym.bench.repeats import interleaved_slices
    calls: list[str] = []

    def case(name, slices):
        def run():
            for k in range(slices):
                calls.append(f"{name}{k}")
                yield float(k + 1)
        return run
    out = interleaved_slices({"a": case("a", 3), "b": case("b", 1)}, repeats=2, warmup=1)
    assert calls == ["a0", "b0", "a1", "a2"] * 3
    assert out == {"a": [6.0, 6.0], "b": [1.0, 1.0]}


def test_bench_cli_json_reports_fresh_process_medians(capsys, monkeypatch, tmp_path):
    """`bench cli --json`: help_s, simulate_s, import_s as medians of fresh processes, each
    with its spread, from the rounds it reports.  The costly simulate and libraries cases are
    swapped for a process that writes to the run's {out} path and one that records it, the
    numba and dataset baselines for bare interpreters (the slow test below runs them as
    written)."""
    from flagella_gym.bench import cli_startup
    seen = tmp_path / "seen.txt"
    monkeypatch.setitem(cli_startup.COMMANDS, "simulate", (
        "python", ["-c", "import sys; open(sys.argv[1], 'w').write('x')", "{out}"]))
    monkeypatch.setitem(cli_startup.COMMANDS, "libraries", (
        "python", ["-c", "import sys, os; open(sys.argv[2], 'a').write(str(os.path.exists("
                   "sys.argv[1])))", "{out}", str(seen)]))
    for name in ("numba", "dataset"):
        monkeypatch.setitem(cli_startup.COMMANDS, name, ("python", ["-c", "pass"]))
    report = _json_report(capsys, ["bench", "cli", "--json", "--repeats", "3"])
    _check_cli_report(report)
    # one warm-up round and three timed ones, each after simulate wrote {out}
    assert seen.read_text() == "True" * 4


@pytest.mark.slow
def test_bench_cli_json_times_the_commands_as_written(capsys):
    """`bench cli --json` with the real commands."""
    _check_cli_report(_json_report(capsys, ["bench", "cli", "--json", "--repeats", "3"]))


def _check_cli_report(report: dict) -> None:
    assert report["repeats"] == 3
    for name in ("help", "simulate", "import", "libraries", "numba", "dataset", "python"):
        rounds = report["rounds_s"][name]
        assert len(rounds) == 3 and min(rounds) > 0.0
        assert report[f"{name}_s"] == pytest.approx(np.median(rounds), rel=1e-12)
        assert report[f"{name}_spread_s"] == pytest.approx(np.ptp(rounds), rel=1e-12)
    assert "flagella" in report["program"]


def test_bench_sweep_json_reports_worker_time_and_projection(capsys):
    report = _json_report(capsys, ["bench", "sweep", "--json", "--sample", "2",
                                   "--repeats", "2"])
    assert report["completed_1_worker"] == report["completed_2_workers"] == 2
    # medians of the rounds, which it reports, with their spread
    rounds = report["rounds"]
    assert len(rounds) == 2 and report["repeats"] == 2
    for key in ("speedup_2_workers", "speedup_2_workers_runs_only"):
        assert report[key] == pytest.approx(np.median([r[key] for r in rounds]), rel=1e-12)
        assert report[f"{key}_spread"] == pytest.approx(np.ptp([r[key] for r in rounds]))
    assert report["worker_s_per_run"] > 0 and report["speedup_2_workers"] > 0
    # the paper sweep's projection: 5460 runs of that worker time on 2 workers
    assert report["projected_paper_sweep_s"] == report["projected_full_sweep_min"] * 60.0
    assert report["projected_paper_sweep_s"] >= 5460 * report["worker_s_per_run"] / 2 * 0.999
    # two runs on two workers: at most 2x, and exactly 2x only if they cost the same
    for r in rounds:
        assert 0.5 <= r["longest_run_share"] < 1.0
        assert r["speedup_bound_2_workers"] == pytest.approx(1.0 / r["longest_run_share"])
    # the report's bound is the tightest round's
    assert report["speedup_bound_2_workers"] == min(r["speedup_bound_2_workers"]
                                                    for r in rounds)
    # the runs' own span excludes the cluster's start-up, which is part of the wall time
    assert report["overhead_s_1_worker"] > 0 and report["overhead_s_2_workers"] > 0
    assert report["speedup_2_workers_runs_only"] > 0


def test_the_speedup_bound_is_set_by_the_longest_run():
    from flagella_gym.bench.sweep import speedup_bound
    assert speedup_bound([1.0, 1.0, 1.0, 1.0]) == 2.0          # even runs pack perfectly
    assert speedup_bound([17.1, 14.1]) == pytest.approx(31.2 / 17.1)
    assert speedup_bound([3.0, 1.0, 1.0, 1.0], workers=3) == 2.0


def test_bench_report_writes_the_page_from_the_saved_results(capsys, tmp_path):
    from flagella_gym.bench.report import measured_on, save_result
    results = tmp_path / "results"
    swimmer = {"rd_tau_per_s": 31.25, "chemoeh_tau_per_s": 8.0, "decoupled_tau_per_s": 30.0,
               "chemoeh_over_rd": 3.906, "decoupled_over_rd": 1.04,
               "ida": {"chemoeh_over_rd": 3.7}, "bdf_speedup_over_ida": {"chemoeh": 3.1},
               "chemoeh_head_velocity": 0.02661}
    save_result("swimmer", swimmer, str(results), argv=["bench", "swimmer", "--save"])
    save_result("evaluate-decoupled", {"shipped": {
        "success_rate": 1.0, "mean_time": 159.2, "mean_final_distance": 0.47,
        "mean_return": 12.53, "episodes": 50, "solver_failures": 0}}, str(results),
        argv=["evaluate", "--model", "decoupled", "--save"])
    page = tmp_path / "benchmarks.md"
    assert main(["bench", "report", "--out", str(page), "--results", str(results)]) == 0
    text = page.read_text()
    meta = measured_on([])
    header = text.splitlines()[2]
    assert meta["date"] in header and f"{os.cpu_count()} cores" in header
    assert f"`{meta['commit']}`" in header
    # each row: the value at its key, formatted, beside its target
    assert "| chemoEH cost / RD cost | 3.91× | ≤ 3× |" in text
    assert "| chemoEH head speed, L/τ | 0.0266 |  |" in text
    assert "| BDF speed-up over IDA, chemoEH | 3.1× |  |" in text
    assert "`flagella-gym bench swimmer --save`" in text
    assert "| shipped | 1.00 | 159 | 0.47 | 12.53 | 50 | 0 |" in text
    assert text.index("## Swimmer cost") < text.index("## Evaluation on the decoupled rung")


def test_the_benchmarks_page_is_written_from_the_saved_results():
    """docs/benchmarks.md is what `bench report` makes of docs/benchmarks/*.json (regenerate
    it with `flagella-gym bench report --out docs/benchmarks.md`)."""
    from flagella_gym.bench.report import load_results, render_page
    docs = Path(__file__).parents[1] / "docs"
    page = render_page(load_results(str(docs / "benchmarks")))
    assert (docs / "benchmarks.md").read_text() == page
