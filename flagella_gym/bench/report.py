"""The benchmarks page (docs/benchmarks.md), written from the benches' own saved JSON.

Every ``flagella-gym bench KIND … --save`` (and ``evaluate … --save``, ``fidelity-report …
--save``) writes its JSON report into a results folder (default ``docs/benchmarks/``) as
``KIND.json``, with what it was measured on: the commit (and whether the working tree had
uncommitted changes), the date, the machine's cores and processor, and the command.  ``flagella-gym bench report --out
docs/benchmarks.md`` turns the folder into the page: one section per saved result, the rows
of :data:`SECTIONS` (what is measured, the figure, the target), and a header naming the
commits, cores and dates.  The README and the docs link to the page instead of copying its
figures, so a figure is written in one place and says when it was measured.
"""

from __future__ import annotations

import datetime
import glob
import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from typing import Any, Callable, Sequence

__all__ = ["Row", "Section", "SECTIONS", "RESULTS_DIR", "save_result", "load_results",
           "render_page", "write_page", "measured_on"]

#: where results are saved and read unless told otherwise (relative to the working directory)
RESULTS_DIR = os.path.join("docs", "benchmarks")


@dataclass(frozen=True)
class Row:
    """One line of a section: ``label`` (what is measured), the value at ``key`` (a dotted
    path into the saved report) formatted by ``fmt``, and the ``target`` as text."""

    label: str
    key: str
    fmt: Callable[[Any], str] | str = "{:.3g}"
    target: str = ""


@dataclass(frozen=True)
class Section:
    """A saved result's part of the page: a title, what the bench does, its rows."""

    title: str
    about: str
    rows: tuple[Row, ...]


def _pct(x: float) -> str:
    return f"{100 * x:.2g} %"


def _signed_pct(x: float) -> str:
    return f"{100 * x:+.2g} %"


def _times(x: float) -> str:
    return f"{x:.3g}×"


def _count(x: float) -> str:
    return f"{x:,.0f}".replace(",", " ")


#: the phase rung's own figures on the fidelity section (label, key under rungs.phase,
#: format, target)
_PHASE_FIDELITY_ROWS = (
    ("mean speed, worst relative error (constant controls)", "speed_rel_err", _pct, "≤ 2 %"),
    ("turning rate, worst error, rad/τ", "turn_rate_err", "{:.2g}", "≤ 0.002"),
    ("γ at the sensors, worst R²", "gamma_r2", "{:.4f}", "≥ 0.98"),
    ("end position / path length, median", "median_path_rel_err", _pct, "≤ 10 %"),
    ("heading, median error, rad", "median_heading_err", "{:.2f}", "≤ 0.2"),
    ("mean path length, signed relative error", "path_length_rel_err", _signed_pct,
     "within ±5 %"),
    ("mean net displacement, signed relative error", "net_displacement_rel_err", _signed_pct,
     "within ±5 %"),
    ("sd of the 20 τ heading change, signed relative error", "heading_sd_rel_err",
     _signed_pct, "within ±5 %"),
    ("RMS turning rate over each hold, signed relative error", "rms_turn_rate_rel_err",
     _signed_pct, "within ±5 %"))

SECTIONS: dict[str, Section] = {
    "rd": Section(
        "RD solver", "RD at the notebook's example (100 τ) against the notebook formulation "
        "(explicit γ_t, scipy BDF) run in the same process; the bull-sperm set; a sample of the "
        "paper grid on both.",
        (Row("speed-up over the notebook formulation, compiled BDF", "speedup", _times, "≥ 10×"),
         Row("speed-up over the notebook formulation, SUNDIALS IDA", "speedup_ida", _times),
         Row("limit cycle against the notebook's, R²", "r2_limit_cycle", "{:.9f}"),
         Row("bull-sperm set, 101 points, τ per second (BDF)", "bull_sperm_tau_per_s", "{:.1f}",
             "≥ 20"),
         Row("bull-sperm set, τ per second (IDA)", "bull_sperm_tau_per_s_ida", "{:.1f}"),
         Row("paper-grid sample completed (BDF)", "grid_sample.completed", "{}"),
         Row("paper-grid sample completed (notebook formulation)",
             "grid_sample.baseline_completed", "{}"),
         Row("paper-grid sample size", "grid_sample.n", "{}", "all complete"))),
    "swimmer": Section(
        "Swimmer cost", "RD, chemoEH and the decoupled swimmer at the bull-sperm set, Sp = 1, "
        "60 τ each by default, in interleaved rounds in the same process, each round's three runs "
        "advanced in 10 τ slices in turn (BDF; ratios and τ per second are medians over the "
        "rounds, spreads max − min), then once each on IDA.",
        (Row("RD, τ per second", "rd_tau_per_s", "{:.1f}", "≥ 20"),
         Row("chemoEH, τ per second", "chemoeh_tau_per_s", "{:.2f}", "≥ 5"),
         Row("decoupled, τ per second", "decoupled_tau_per_s", "{:.1f}"),
         Row("chemoEH cost / RD cost", "chemoeh_over_rd", _times, "≤ 3×"),
         Row("chemoEH cost / RD cost, spread over the rounds", "chemoeh_over_rd_spread",
             "{:.2f}"),
         Row("decoupled cost / RD cost", "decoupled_over_rd", _times, "≤ 1.5×"),
         Row("decoupled cost / RD cost, spread over the rounds", "decoupled_over_rd_spread",
             "{:.2f}"),
         Row("interleaved rounds", "repeats", "{}"),
         Row("chemoEH cost / RD cost on IDA", "ida.chemoeh_over_rd", _times),
         Row("BDF speed-up over IDA, chemoEH", "bdf_speedup_over_ida.chemoeh", _times),
         Row("chemoEH head speed, L/τ", "chemoeh_head_velocity", "{:.4f}"))),
    "env": Section(
        "Environments", "Chemotaxis-v0 episodes of random actions (0.5 τ steps, 51 points) "
        "against the same controls on a bare Simulation, in interleaved rounds (medians; "
        "spreads max − min); the batched vector env against "
        "SyncVectorEnv over the same envs; the phase rung; bang-bang actions at the widest "
        "spans.",
        (Row("decoupled env, steps per second", "steps_per_s.decoupled", "{:.0f}"),
         Row("chemoEH env, steps per second", "steps_per_s.chemoeh", "{:.1f}"),
         Row("decoupled env time / raw solver time", "env_over_raw.decoupled", "{:.3f}",
             "≤ 1.10"),
         Row("chemoEH env time / raw solver time", "env_over_raw.chemoeh", "{:.3f}", "≤ 1.10"),
         Row("decoupled env / raw, spread over the rounds", "env_over_raw_spread.decoupled",
             "{:.3f}"),
         Row("chemoEH env / raw, spread over the rounds", "env_over_raw_spread.chemoeh",
             "{:.3f}"),
         Row("batched vector env (8 decoupled) / SyncVectorEnv, throughput", "batched_speedup",
             _times, "≥ 3× (2 cores bound it near 2×)"),
         Row("batched vector env / SyncVectorEnv on IDA", "vector.batched_over_sync_ida",
             _times),
         Row("phase rung, one env, steps per second", "phase_steps_per_s", _count, "≥ 5 000"),
         Row("phase rung, 1024 envs through make_vec, swimmer-steps per second",
             "phase_vector_steps_per_s", _count, "≥ 200 000"),
         Row("phase rung, one env / decoupled env", "phase_over_decoupled", _times, "≥ 30×"),
         Row("phase rung, 1024 envs / one decoupled env", "phase_vector_over_decoupled",
             _times, "≥ 1000×"),
         Row("surrogate rung (recommended for training), one env, steps per second",
             "fast_steps_per_s", _count),
         Row("surrogate rung, 1024 envs through make_vec, swimmer-steps per second",
             "fast_vector_steps_per_s", _count),
         Row("surrogate rung, one env / decoupled env", "fast_over_decoupled", _times,
             "≥ 30×"),
         Row("surrogate rung, 1024 envs / one decoupled env", "fast_vector_over_decoupled",
             _times, "≥ 1000×"),
         Row("vector recorder on every 64th swimmer, speed ratio", "recorder_speed_ratio",
             "{:.2f}", "≥ 0.9"),
         Row("widest spans / default spans, decoupled steps per second",
             "wide_over_default", "{:.2f}", "≥ 1/3"))),
    "sweep": Section(
        "Sweeps on Dask", "A random sample of the paper grid (RD, 100 τ, 101 points, modes "
        "stored) into fresh stores with a 1-worker and a 2-worker embedded cluster, the two in "
        "turn for several rounds; medians over the rounds, spreads max − min.",
        (Row("runs in the sample", "sample", "{}"),
         Row("worker seconds per run", "worker_s_per_run", "{:.2f}"),
         Row("2-worker speed-up (wall, cluster start-up included)", "speedup_2_workers",
             _times, "≥ 1.8×"),
         Row("2-worker speed-up, spread over the rounds", "speedup_2_workers_spread",
             "{:.2f}"),
         Row("2-worker speed-up, first run's start to last run's end",
             "speedup_2_workers_runs_only", _times),
         Row("each run's worker time with both cores busy over one core's",
             "run_time_ratio_2_workers", "{:.2f}"),
         Row("most the sample's run times allow", "speedup_bound_2_workers", _times),
         Row("2-worker efficiency", "efficiency_2_workers", "{:.2f}"),
         Row("projected full paper sweep (5460 runs, 2 workers), minutes",
             "projected_full_sweep_min", "{:.0f}"))),
    "rollouts": Section(
        "Rollouts on Dask workers", "SB3 vector-env rollouts of decoupled Chemotaxis-v0 envs "
        "(seeded, uniform random actions, in lock step as PPO collects them) on DaskVecEnv with "
        "an embedded cluster of 1 and of 2 workers and on SubprocVecEnv (one process per env), "
        "16 envs each, and 2-env ones of each for the overhead; in every round the cases take "
        "turns 10 lock steps at a time (one untimed round first); medians over the rounds, "
        "spreads max − min. docs/training.md says what bounds the speed-up.",
        (Row("envs", "envs", "{}"),
         Row("1 worker, env steps per second", "steps_per_s_1_worker", "{:.1f}"),
         Row("2 workers, env steps per second", "steps_per_s_2_workers", "{:.1f}"),
         Row("SubprocVecEnv, env steps per second", "steps_per_s_subproc", "{:.1f}"),
         Row("2-worker speed-up", "speedup_2_workers", _times, "≥ 1.8×"),
         Row("2-worker speed-up, spread over the rounds", "speedup_2_workers_spread",
             "{:.2f}"),
         Row("most a lock-step vector env can reach with these step times",
             "lockstep_bound_2_workers", _times),
         Row("coefficient of variation of one env's step time", "step_time_cv", "{:.2f}"),
         Row("2 envs on 2 workers, time per step over SubprocVecEnv's, minus 1",
             "overhead_vs_subproc", _pct, "≤ 10 %"),
         Row("overhead, spread over the rounds", "overhead_vs_subproc_spread", _pct),
         Row("all envs, time per step over SubprocVecEnv's (OS-balanced), minus 1",
             "many_envs_vs_subproc", _pct))),
    "cli": Section(
        "Command-line start-up", "Fresh processes of the `flagella-gym` console script, "
        "interleaved round by round after one untimed round (numba's cache warm); medians, "
        "spreads max − min.",
        (Row("`flagella-gym --help`, s", "help_s", "{:.2f}", "≤ 0.5"),
         Row("`flagella-gym simulate rd --t-end 0.1 --out x.nc`, s", "simulate_s", "{:.2f}",
             "≤ 1.0"),
         Row("`python -c 'import flagella_gym'`, s", "import_s", "{:.2f}"),
         Row("floor of any compiled kernel: first call of a cached one-line numba "
             "function, s", "numba_s", "{:.2f}"),
         Row("floor of any result: import xarray, build a Dataset, s", "dataset_s", "{:.2f}"),
         Row("both, and write the Dataset to netCDF, s", "libraries_s", "{:.2f}"),
         Row("`python -c pass` (the interpreter alone), s", "python_s", "{:.2f}"),
         Row("`--help`, spread, s", "help_spread_s", "{:.2f}"),
         Row("`simulate`, spread, s", "simulate_spread_s", "{:.2f}"),
         Row("fresh processes per command", "repeats", "{}"))),
    "fidelity": Section(
        "Fast rung fidelity", "The fast rungs against the decoupled swimmer: constant "
        "controls at grid-cell centres (off the phase table's grid), and random 2 τ controls "
        "over 100 τ on held-out seeds; the decoupled swimmer against itself started 1 % of a "
        "period late (its own predictability). The rows without a rung's name are the fast "
        "rung's (the surrogate, docs/surrogate.md); the phase rung's follow.",
        (Row("fast rung", "fast_rung", "{}"),
         Row("mean speed, worst relative error (constant controls)", "speed_rel_err", _pct,
             "≤ 2 %"),
         Row("turning rate, worst error, rad/τ (constant controls)", "turn_rate_err",
             "{:.2g}", "≤ 0.002"),
         Row("γ at the sensors, worst R² (constant controls)", "gamma_r2", "{:.4f}", "≥ 0.98"),
         Row("end position / path length, worst (random controls)", "path_rel_err", _pct),
         Row("end position / path length, mean (random controls)", "path_rel_err_mean", _pct),
         Row("heading, worst error, rad (random controls)", "heading_err", "{:.2f}"),
         Row("heading, mean error, rad (random controls)", "heading_err_mean", "{:.2f}"),
         Row("end position / path length, median (random controls)", "median_path_rel_err",
             _pct, "≤ 10 %"),
         Row("end position / path length, 90th percentile", "p90_path_rel_err", _pct),
         Row("heading, median error, rad (random controls)", "median_heading_err",
             "{:.2f}", "≤ 0.2"),
         Row("heading, 90th percentile, rad", "p90_heading_err", "{:.2f}"),
         Row("mean path length, signed relative error", "path_length_rel_err", _signed_pct,
             "within ±5 %"),
         Row("mean net displacement, signed relative error", "net_displacement_rel_err",
             _signed_pct, "within ±5 %"),
         Row("sd of the 20 τ heading change, signed relative error", "heading_sd_rel_err",
             _signed_pct, "within ±5 %"),
         Row("RMS turning rate over each hold, signed relative error",
             "rms_turn_rate_rel_err", _signed_pct, "within ±5 %"),
         *(Row(f"phase rung: {label}", f"rungs.phase.{key}", fmt, target)
           for label, key, fmt, target in _PHASE_FIDELITY_ROWS),
         Row("decoupled against itself 1 % of a period late: path, worst",
             "self.path_rel_err", _pct),
         Row("decoupled against itself: heading, worst, rad", "self.heading_err", "{:.3f}"),
         Row("decoupled against itself: path, mean", "self.path_rel_err_mean", _pct),
         Row("decoupled against itself: heading, mean, rad", "self.heading_err_mean",
             "{:.3f}"),
         Row("held-out sequences", "sequences.count", "{}"),
         Row("past the decoupling region (chemoEH viscosity table vs chemoEH): speed at "
             "Sp 3, 5, 8, worst relative error", "beyond_decoupling.speed_rel_err", _pct,
             "≤ 2 %"),
         Row("past the decoupling region: turning at Sp 3, 5, 8, worst error, rad/τ",
             "beyond_decoupling.turn_rate_err", "{:.2g}", "≤ 0.002"),
         Row("past the decoupling region: speed at every cell centre past Sp 2, worst "
             "relative error", "beyond_decoupling.cells.speed_rel_err", _pct),
         Row("past the decoupling region: random Sp every 4 τ, end position / path length, "
             "median", "beyond_decoupling.sequences.median_path_rel_err", _pct),
         Row("past the decoupling region: random Sp, mean net displacement, signed relative "
             "error", "beyond_decoupling.sequences.displacement_rel_err", _pct))),
    "phase": Section(
        "Phase model speed", "Raw phase-model steps (0.5 τ each) at N = 1 and N = 1024 "
        "against the decoupled Simulation's set_params + advance in the same run.",
        (Row("N = 1, steps per second", "phase_steps_per_s_n1", _count),
         Row("N = 1024, swimmer-steps per second", "phase_steps_per_s_n1024", _count),
         Row("N = 1024 on all numba threads, swimmer-steps per second",
             "phase_steps_per_s_n1024_parallel", _count),
         Row("N = 1 / decoupled", "n1_over_decoupled", _times),
         Row("N = 1024 / decoupled", "vector_over_decoupled", _times))),
}

#: saved evaluations (``evaluate --save``) are ``evaluate-<rung>.json``
EVALUATION_PREFIX = "evaluate-"
#: the saved policy-fidelity report (``fidelity-report --save``)
FIDELITY_REPORT = "fidelity-report"


def measured_on(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """What a result was measured on: commit (``+`` if the package's sources had uncommitted
    changes), UTC date, cores, processor, platform, Python, and the command."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", "-C", root, *args], capture_output=True, text=True,
                                  timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""
    commit = git("rev-parse", "--short=10", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no", "--", "flagella_gym"))
    return {"commit": commit + ("+" if commit and dirty else ""),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
            "cores": os.cpu_count(), "processor": _processor(),
            "platform": f"{platform.system()} {platform.machine()}",
            "python": platform.python_version(),
            "command": "flagella-gym " + " ".join(argv if argv is not None else sys.argv[1:])}


def _processor() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def save_result(name: str, report: dict, folder: str = RESULTS_DIR,
                argv: Sequence[str] | None = None) -> str:
    """Write ``report`` with :func:`measured_on` as ``folder/name.json``; returns the path."""
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{name}.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"bench": name, "measured_on": measured_on(argv), "report": report}, f,
                  indent=1, default=_plain)
        f.write("\n")
    os.replace(tmp, path)
    return path


def _plain(value):
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def load_results(folder: str = RESULTS_DIR) -> dict[str, dict]:
    """Every saved result in ``folder`` by name (ValueError if there is none)."""
    paths = sorted(glob.glob(os.path.join(folder, "*.json")))
    if not paths:
        raise ValueError(f"results: no saved bench results in {folder!r} (run a bench with "
                         "--save first, e.g. `flagella-gym bench swimmer --save`)")
    out = {}
    for path in paths:
        with open(path) as f:
            data = json.load(f)
        out[data.get("bench") or os.path.splitext(os.path.basename(path))[0]] = data
    return out


def _lookup(report: dict, key: str) -> Any:
    value: Any = report
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def _format(row: Row, value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return row.fmt(value) if callable(row.fmt) else row.fmt.format(value)


def _header(results: dict[str, dict]) -> list[str]:
    meta = [r["measured_on"] for r in results.values()]
    commits = sorted({m["commit"] for m in meta})
    dates = sorted({m["date"] for m in meta})
    machines = sorted({f"{m['cores']} cores, {m['processor']} ({m['platform']})" for m in meta})
    span = dates[0] if len(dates) == 1 else f"{dates[0]} to {dates[-1]}"
    lines = ["# Benchmarks", "",
             f"Measured on {span} at commit{'s' if len(commits) > 1 else ''} "
             f"{', '.join(f'`{c}`' for c in commits)}, on {'; '.join(machines)}.", "",
             "Written by `flagella-gym bench report --out docs/benchmarks.md` from the results "
             "each bench saved with `--save` (`docs/benchmarks/*.json`, with the command that "
             "made each); every ratio's baseline was measured in the same run. A commit "
             "ending in `+` had uncommitted changes to the package.", ""]
    return lines


def _evaluation(name: str, data: dict) -> list[str]:
    meta, table = data["measured_on"], data["report"]
    rung = name[len(EVALUATION_PREFIX):]
    lines = [f"## Evaluation on the {rung} rung", "",
             f"`{meta['command']}` (commit `{meta['commit']}`, {meta['date']}): the shipped "
             "policy, the scripted curvature controller and random actions on the same "
             "held-out seeds.", "",
             "| policy | success rate | time to source (τ, successes) | final distance (L) | "
             "mean return | episodes | solver failures |", "|---|---|---|---|---|---|---|"]
    for policy, r in table.items():
        if r.get("actions") == "sampled":
            policy = f"{policy} (actions drawn)"
        time = r.get("mean_time")
        time = "–" if time is None or not math.isfinite(time) else f"{time:.0f}"
        lines.append(f"| {policy} | {r['success_rate']:.2f} | {time} | "
                     f"{r['mean_final_distance']:.2f} | {r['mean_return']:.2f} | "
                     f"{r['episodes']} | {r['solver_failures']} |")
    return lines + [""]


def _fidelity_report(name: str, data: dict) -> list[str]:
    from ..agents.fidelity_report import format_markdown
    meta, report = data["measured_on"], data["report"]
    episodes = ", ".join(f"{r} {n}" for r, n in report["episodes"].items())
    return ["## Policy fidelity: controller rankings across rungs", "",
            f"`{meta['command']}` (commit `{meta['commit']}`, {meta['date']}): a panel of "
            f"controllers on the same held-out seeds from {report['seed']} ({episodes} per "
            "controller) of the shipped policy's task, each pair judged on the seeds both "
            "rungs ran; 95 % intervals (Wilson for success, bootstrap for the mean return). "
            "SRCC: Spearman's rank correlation of the mean returns; MMRV: SIMPLER's mean "
            "maximum rank violation of the success rates ([docs/policy-fidelity.md]"
            "(policy-fidelity.md)).", "", format_markdown(report)]


def _section(name: str, data: dict) -> list[str]:
    meta, report = data["measured_on"], data["report"]
    section = SECTIONS.get(name)
    if section is None:   # a result without a layout: its top-level numbers
        rows = tuple(Row(k, k) for k, v in report.items() if isinstance(v, (int, float))
                     and not isinstance(v, bool))
        section = Section(name, "", rows)
    lines = [f"## {section.title}", "",
             f"`{meta['command']}` (commit `{meta['commit']}`, {meta['date']}). "
             f"{section.about}".rstrip(), "",
             "| measured | value | target |", "|---|---|---|"]
    for row in section.rows:
        lines.append(f"| {row.label} | {_format(row, _lookup(report, row.key))} | "
                     f"{row.target} |")
    return lines + [""]


def render_page(results: dict[str, dict]) -> str:
    """docs/benchmarks.md from :func:`load_results`' output: the header, then the sections in
    :data:`SECTIONS`' order, then evaluations, the policy-fidelity report, then anything else
    saved."""
    order = [n for n in SECTIONS if n in results]
    order += sorted(n for n in results if n.startswith(EVALUATION_PREFIX))
    order += [n for n in (FIDELITY_REPORT,) if n in results]
    order += sorted(n for n in results if n not in order)
    lines = _header(results)
    for name in order:
        render = (_evaluation if name.startswith(EVALUATION_PREFIX) else
                  _fidelity_report if name == FIDELITY_REPORT else _section)
        lines += render(name, results[name])
    return "\n".join(lines).rstrip() + "\n"


def write_page(out: str, folder: str = RESULTS_DIR) -> dict:
    """Render the results in ``folder`` into ``out``; returns a summary (path, sections)."""
    results = load_results(folder)
    page = render_page(results)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as f:
        f.write(page)
    return {"out": os.path.abspath(out), "results": sorted(results)}
