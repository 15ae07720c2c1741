"""The policy-fidelity report: its statistics against independent computations, and the
`fidelity-report` command's contract on a small panel."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from flagella_gym.agents.ranking import (compare_rungs, mean_interval, mmrv,
                                         recovered_fraction, srcc, wilson_interval)


def test_wilson_interval_matches_its_closed_form_and_stays_in_the_unit_interval():
    # Wilson (1927) for 8/10 at z = 1.96: centre (0.8 + 0.19208)/1.38416, half-width
    # 1.96·sqrt(0.016 + 0.0096040)/1.38416; at 0/10 the lower end is 0 and the upper 0.2775
    low, high = wilson_interval(8, 10)
    assert (low, high) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10)[1] == 1.0
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(11, 10)


def test_bootstrap_interval_of_the_mean_covers_the_normal_one():
    """A large normal sample: the percentile bootstrap agrees with mean ± 1.96 sd/√n."""
    x = np.random.default_rng(1).normal(2.0, 1.0, 2000)
    low, high = mean_interval(x)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert low == pytest.approx(x.mean() - half, abs=0.01)
    assert high == pytest.approx(x.mean() + half, abs=0.01)
    assert mean_interval(x) == (low, high)     # seeded: the same values, the same interval


def test_recovered_fraction_is_the_share_of_the_gap_with_a_bootstrap_interval():
    """(mean(after) − mean(before)) / (mean(source) − mean(before)): 8 of 40 seeds before,
    28 after, the source rung always succeeds -> (0.7 − 0.2) / 0.8 = 0.625.  With the
    source and the before-seeds fixed (all ones, all zeros) the interval is the bootstrap
    interval of the after-rate, 0.5 ± 1.96·√(0.25/40) for 20 of 40."""
    before = np.array([1] * 8 + [0] * 32)
    after = np.array([1] * 8 + [1] * 20 + [0] * 12)
    share, low, high = recovered_fraction(np.ones(100), before, after)
    assert share == pytest.approx(0.625, abs=1e-12)
    assert low < share < high
    share, low, high = recovered_fraction(np.ones(100), np.zeros(40),
                                          np.array([1] * 20 + [0] * 20))
    half = 1.96 * math.sqrt(0.25 / 40)
    assert share == 0.5 and (low, high) == pytest.approx((0.5 - half, 0.5 + half), abs=0.03)
    with pytest.raises(ValueError, match="source: .* no gap"):
        recovered_fraction(np.zeros(10), np.zeros(4), np.ones(4))
    # resampled as pairs: a fine-tuned policy that does exactly what the pretrained one did
    # recovers nothing in every resample (pairs resampled apart would spread around 0)
    same = np.array([0, 1] * 20)
    assert recovered_fraction(np.ones(100), same, same) == (0.0, 0.0, 0.0)


def test_srcc_is_spearmans_rank_correlation():
    # ranks (1, 3, 2, 4, 5): Σd² = 2 over 5 items without ties, 1 − 6·2/(5·24) = 0.9, whatever
    # the values (their Pearson correlation is 0.74); reversed order −1
    assert srcc([1, 2, 3, 4, 5], [10, 300, 20, 400, 5000]) == pytest.approx(0.9)
    assert srcc([1, 2, 3], [3, 2, 1]) == pytest.approx(-1.0)
    assert math.isnan(srcc([1, 2, 3], [5, 5, 5]))


def test_mmrv_is_simplers_mean_maximum_rank_violation():
    """Hand computation: R = (0.9, 0.5, 0.1), S swaps the first two.  Controller 0's worst
    violation is |0.9 − 0.5| = 0.4, controller 1's the same, controller 2 none: 0.8/3."""
    assert mmrv([0.9, 0.5, 0.1], [0.6, 0.7, 0.0]) == pytest.approx(0.8 / 3)
    assert mmrv([0.9, 0.5, 0.1], [0.8, 0.3, 0.2]) == 0.0   # same order, other values
    # a tie on the tested rung where the reference has an order counts for the controller
    # the reference puts lower (SIMPLER's indicator (S_i < S_j) ≠ (R_i < R_j)): 0.4 and 0
    assert mmrv([0.2, 0.6], [0.5, 0.5]) == pytest.approx(0.2)


def test_compare_rungs_names_the_controller_with_the_largest_gap():
    reference = {"a": {"success_rate": 0.9, "mean_return": 9.0},
                 "b": {"success_rate": 0.5, "mean_return": 4.0},
                 "c": {"success_rate": 0.1, "mean_return": 1.0}}
    tested = {"a": {"success_rate": 0.8, "mean_return": 8.0},
              "b": {"success_rate": 0.1, "mean_return": 0.5},
              "c": {"success_rate": 0.2, "mean_return": 2.0}}
    pair = compare_rungs(reference, tested)
    assert pair["max_success_gap"] == pytest.approx(0.4) and pair["max_gap_controller"] == "b"
    assert pair["srcc"] == pytest.approx(0.5)        # b and c swap: 1 − 6·2/(3·8)
    assert pair["mmrv"] == pytest.approx((0 + 0.4 + 0.4) / 3)


@pytest.mark.parametrize("items, rungs, message", [
    (["chemoeh=0"], None, "rung-episodes must be RUNG=N and N ≥ 1, got 'chemoeh=0'"),
    (["phase"], None, "got 'phase'"),
    (["surrogate=5"], ("phase", "chemoeh"), "RUNG one of phase|chemoeh"),
])
def test_rung_counts_read_rung_equals_n_and_name_the_option(items, rungs, message):
    """The RUNG=N lists of fidelity-report and the agents' scripts: counts per rung, and a
    bad item refused with the option, the valid form and the item."""
    from flagella_gym.agents.evaluation import rung_counts
    assert rung_counts([" chemoeh=20", "phase=200"], "rung-episodes") == {"chemoeh": 20,
                                                                          "phase": 200}
    with pytest.raises(ValueError, match=message.replace("|", r"\|")):
        rung_counts(items, "rung-episodes", rungs)


def test_fidelity_report_command_contract_and_resume(tmp_path):
    """`fidelity-report --rungs phase,decoupled --episodes N --seed S --json`: the last stdout
    line holds controllers → rung → success_rate, mean_return, success_ci, return_ci and
    pairs → "phase:decoupled" → srcc, mmrv, max_success_gap, on the seeds both rungs ran;
    the stored episodes are the ones a user plays by hand; a rerun on the same folder plays
    no episode and reports the same."""
    out = tmp_path / "report"
    cmd = [sys.executable, "-m", "flagella_gym.cli", "fidelity-report", "--rungs",
           "phase,decoupled", "--episodes", "2", "--rung-episodes", "decoupled=1", "--seed",
           "10000", "--controllers", "shipped,random", "--workers", "1", "--out", str(out),
           "--json"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["episodes"] == {"phase": 2, "decoupled": 1}
    for name in ("shipped", "random"):
        for rung in ("phase", "decoupled"):
            c = report["controllers"][name][rung]
            assert 0.0 <= c["success_rate"] <= 1.0
            assert c["success_ci"][0] <= c["success_rate"] <= c["success_ci"][1]
            assert c["return_ci"][0] <= c["mean_return"] <= c["return_ci"][1]
    stored = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(stored) == 2 * 2 + 2 * 1

    def outcome(rung, controller, seed):
        [row] = [r for r in stored if (r["rung"], r["controller"], r["seed"]) ==
                 (rung, controller, seed)]
        return row

    # the pair is judged on seed 10000 alone, the one seed both rungs ran
    pair = report["pairs"]["phase:decoupled"]
    assert pair["seeds"] == 1
    gaps = [abs(outcome("phase", n, 10000)["success"] - outcome("decoupled", n, 10000)["success"])
            for n in ("shipped", "random")]
    assert pair["max_success_gap"] == max(gaps) and 0.0 <= pair["mmrv"] <= 1.0
    assert pair["paired"]["random"]["phase"]["success_rate"] == outcome("phase", "random",
                                                                         10000)["success"]
    assert pair["srcc"] is None or -1.0 <= pair["srcc"] <= 1.0
    # paired seeds: the stored random-action episode on seed 10001 is the one a user plays
    # with the env and controller made by hand
    import gymnasium as gym
    from flagella_gym.agents.controllers import RandomController
    from flagella_gym.agents.evaluation import run_episode
    env = gym.make("flagella_gym/Chemotaxis-v0", model="phase", control_interval=2.0)
    by_hand = run_episode(env, RandomController(env.unwrapped.action_names, seed=10001), 10001)
    row = outcome("phase", "random", 10001)
    assert row["episode_return"] == by_hand.episode_return and row["steps"] == by_hand.steps
    lines = (out / "episodes.jsonl").read_text()
    results = tmp_path / "results"
    again = subprocess.run(cmd + ["--save", str(results)], capture_output=True, text=True,
                           timeout=900)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout.strip().splitlines()[-1]) == report
    assert (out / "episodes.jsonl").read_text() == lines      # nothing played again
    # --save: the report as `bench report` reads it, and its section of the page
    saved = json.loads((results / "fidelity-report.json").read_text())
    assert saved["report"] == report and "fidelity-report" in saved["measured_on"]["command"]
    from flagella_gym.bench.report import load_results, render_page
    page = render_page(load_results(str(results)))
    assert "## Policy fidelity" in page and "| phase:decoupled | 1 |" in page
    assert (out / "fidelity.png").stat().st_size > 0
    assert "phase:decoupled" in (out / "fidelity.md").read_text()


def test_fidelity_report_refuses_an_unknown_rung_naming_it():
    proc = subprocess.run([sys.executable, "-m", "flagella_gym.cli", "fidelity-report",
                           "--rungs", "phase,lattice", "--episodes", "1"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "rungs must be distinct names" in proc.stderr
    assert "lattice" in proc.stderr and "Traceback" not in proc.stderr
