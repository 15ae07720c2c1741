"""Command line: ``flagella-gym simulate | plot | view | demo | sweep | fit | compare | train |
evaluate | fidelity-report | bench | phase-tables | surrogate-build | wellposedness |
parameters``.

Every command that computes something prints a JSON summary as its last stdout line.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import Callable, Sequence

__all__ = ["main"]


def _json_default(value):
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def _emit(summary: dict) -> None:
    """Print ``summary`` as one JSON line (NaN becomes null)."""
    from .strict_json import strict
    print(json.dumps(strict(summary), default=_json_default), flush=True)


def _add_declared(p: argparse.ArgumentParser, cls: type, skip: tuple[str, ...] = (),
                  preset_sets: frozenset[str] = frozenset()) -> None:
    """One flag per declared field of the parameter dataclass ``cls``: ``--mu-a`` for
    ``mu_a``, ``--no-feedback`` for a switch that is on by default; help, valid values and
    default from the declaration.  Omitted flags parse to None (the declared default, or
    the preset's value, for the fields in ``preset_sets``, applies)."""
    from .parameters import declared, valid_values
    for f in declared(cls):
        if f.name in skip:
            continue
        meta = f.metadata
        unit = f" {meta['unit']}" if meta["unit"] else ""
        default = ("default: the preset's" if f.name in preset_sets
                   else f"default {f.default!r}{unit}")
        if isinstance(f.default, bool):
            flag, action = (f"--no-{f.name}", "store_false") if f.default else \
                (f"--{f.name}", "store_true")
            p.add_argument(flag.replace("_", "-"), dest=f.name, action=action, default=None,
                           help=f"{meta['help']} (default {f.default})")
            continue
        kind = int if isinstance(f.default, int) else (str if meta["choices"] else float)
        p.add_argument("--" + f.name.replace("_", "-"), dest=f.name, type=kind, default=None,
                       choices=meta["choices"], metavar=None if meta["choices"] else "X",
                       help=f"{meta['help']}; {valid_values(f)}, {default}")


def _declared_values(args: argparse.Namespace, cls: type) -> dict:
    """The declared fields of ``cls`` that were given on the command line."""
    from .parameters import declared
    return {f.name: getattr(args, f.name) for f in declared(cls)
            if getattr(args, f.name, None) is not None}


def _add_model_args(p: argparse.ArgumentParser, params_type: type) -> None:
    """--preset and one flag per declared field of ``params_type``."""
    from .parameters import PRESETS
    preset_sets = frozenset().union(*PRESETS.values())
    p.add_argument("--preset", choices=sorted(PRESETS), default="bull-sperm",
                   help=f"start from a named parameter set, which sets "
                        f"{', '.join(sorted(preset_sets))} (default: bull-sperm)")
    _add_declared(p, params_type, preset_sets=preset_sets)


def _add_run_args(p: argparse.ArgumentParser) -> None:
    from .simulation import SolverOptions
    p.add_argument("--t-end", type=float, default=100.0, help="simulated time, τ (default 100)")
    _add_declared(p, SolverOptions)
    p.add_argument("--save-every", type=float, default=0.01, help="output interval, τ")
    p.add_argument("--out", help="write the result to this netCDF file")
    p.add_argument("--plot", help="also write kymographs to this PNG")
    p.add_argument("--rerun", metavar="FILE.rrd", help="also write a rerun recording")


def _model_params(args: argparse.Namespace):
    """The model's parameters (MotorParams, SwimmerParams, ...) from the preset and the given
    options."""
    from .models import get_model
    from .parameters import PRESETS
    cls = get_model(args.model).params_type
    return cls(**{**PRESETS[args.preset], **_declared_values(args, cls)})


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .analysis import summarize
    from .analysis.swimming import swimming_measures
    from .simulation import SolverOptions, simulate
    from .simulation.results import save
    params = _model_params(args)
    options = SolverOptions(**_declared_values(args, SolverOptions))
    ds = simulate(args.model, params, args.t_end, options=options, save_every=args.save_every)
    summary = summarize(ds)
    if "theta0" in ds and ds.attrs["status"] == "completed":   # a swimmer
        summary["swimming"] = swimming_measures(ds)
    if args.out:
        save(ds, args.out)
        summary["out"] = os.path.abspath(args.out)
    if args.plot:
        from .figures.beats import plot_result
        plot_result(ds, args.plot)
        summary["plot"] = os.path.abspath(args.plot)
    if args.rerun:
        from .recording import record_result
        record_result(ds, args.rerun)
        summary["rerun"] = os.path.abspath(args.rerun)
    _emit(summary)
    return 0 if ds.attrs["status"] == "completed" else 1


def _cmd_parameters(args: argparse.Namespace) -> int:
    from .simulation.options import parameter_documentation
    print(parameter_documentation(), end="")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    import shutil
    import subprocess
    if not os.path.isfile(args.file):
        raise ValueError(f"file: no such recording {args.file!r}")
    viewer = shutil.which("rerun") or os.path.join(os.path.dirname(sys.executable), "rerun")
    if not os.path.exists(viewer):
        print("the rerun viewer is not installed here; install rerun-sdk (pip install "
              f"'rerun-sdk==0.41.*') and run: rerun {args.file}", file=sys.stderr)
        return 1
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            or sys.platform in ("darwin", "win32")):
        print(f"no display here: copy {args.file} to a machine with a screen and run "
              f"`rerun {os.path.basename(args.file)}`, or open it at https://rerun.io/viewer "
              "(version 0.41)", file=sys.stderr)
        return 1
    return subprocess.call([viewer, args.file])


def _bench_done(name: str, report: dict, args: argparse.Namespace) -> int:
    """Save ``report`` if ``--save`` was given (:mod:`.bench.report`), then print it."""
    if getattr(args, "save", None):
        from .bench.report import save_result
        save_result(name, report, args.save, argv=args.argv)
    _emit(report)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench.rd import run_rd_bench
    log = (lambda *_: None) if args.json else print
    report = run_rd_bench(sample=args.sample, seed=args.seed, t_end=args.t_end,
                          baseline_budget_s=args.baseline_budget, log=log)
    if getattr(args, "save", None):
        from .bench.report import save_result
        save_result("rd", report, args.save, argv=args.argv)
    if not args.json:
        report = {k: v for k, v in report.items() if k != "grid_sample"} | {
            "grid_sample": {k: v for k, v in report["grid_sample"].items() if k != "runs"}}
    _emit(report)
    return 0


def _cmd_bench_report(args: argparse.Namespace) -> int:
    from .bench.report import write_page
    _emit(write_page(args.out, args.results))
    return 0


def _cmd_bench_swimmer(args: argparse.Namespace) -> int:
    from .bench.swimmer import run_swimmer_bench
    return _bench_done("swimmer", run_swimmer_bench(
        t_end=args.t_end, repeats=args.repeats, log=(lambda *_: None) if args.json else print),
        args)


def _cmd_bench_env(args: argparse.Namespace) -> int:
    from .bench.env import run_env_bench
    return _bench_done("env", run_env_bench(
        steps=args.steps, repeats=args.repeats, log=(lambda *_: None) if args.json else print),
        args)


def _cmd_bench_rollouts(args: argparse.Namespace) -> int:
    from .bench.rollouts import run_rollouts_bench
    return _bench_done("rollouts", run_rollouts_bench(
        envs=args.envs, steps=args.steps, repeats=args.repeats,
        log=(lambda *_: None) if args.json else print), args)


def _cmd_bench_cli(args: argparse.Namespace) -> int:
    from .bench.cli_startup import run_cli_bench
    return _bench_done("cli", run_cli_bench(
        repeats=args.repeats, log=(lambda *_: None) if args.json else print), args)


def _cmd_plot(args: argparse.Namespace) -> int:
    from .figures.beats import plot_result
    from .simulation.results import load
    plot_result(load(args.result), args.out)
    _emit({"plot": os.path.abspath(args.out)})
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo
    _emit(run_demo(args.out, model=args.model, seed=args.seed))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    import dataclasses
    from .sweeps import load_spec, run_sweep
    spec = load_spec(args.spec)
    if args.output:
        spec = dataclasses.replace(spec, output=args.output)
    _emit(run_sweep(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                    progress=not args.no_progress))
    return 0


def _cmd_bench_sweep(args: argparse.Namespace) -> int:
    from .bench.sweep import SWEEP_BENCH_SAMPLE, early_stop_effect, run_sweep_bench
    log = (lambda *_: None) if args.json else print
    sample = SWEEP_BENCH_SAMPLE if args.sample is None else args.sample
    report = run_sweep_bench(sample=sample, seed=args.seed, repeats=args.repeats, log=log)
    if args.early_stop:
        report["early_stop"] = early_stop_effect(sample=args.early_stop, log=log)
    return _bench_done("sweep", report, args)


def _fit_inputs(args: argparse.Namespace) -> tuple[list[str], list[str] | None]:
    """The data files (folders expanded) and the sweep stores of ``fit`` / ``compare``
    (checked when read), with ``--max-evaluations`` and ``--omega-bar`` checked."""
    from .analysis.waveforms import data_files
    files = data_files(args.data)
    if args.max_evaluations < 1:
        raise ValueError(f"max-evaluations must be an integer in [1, inf), got "
                         f"{args.max_evaluations}")
    if args.omega_bar is not None and not (math.isfinite(args.omega_bar) and args.omega_bar > 0):
        raise ValueError(f"omega-bar must be a finite number in (0, inf), got {args.omega_bar}")
    return files, args.sweep


def _cmd_fit(args: argparse.Namespace) -> int:
    from .fitting.cells import batch_summary, fit_cells, write_csv
    files, stores = _fit_inputs(args)
    log = (lambda *_: None) if args.json else print
    cells = fit_cells(files, args.model, stores, refine_fit=args.refine,
                      max_evaluations=args.max_evaluations, omega_bar=args.omega_bar,
                      cell=args.cell, fps=args.fps, log=log)
    summary = cells[0].summary if len(cells) == 1 else batch_summary(cells)
    if args.csv:
        summary["csv"] = write_csv([c.summary for c in cells], args.csv)
    if args.plot:
        if len(cells) == 1 and args.model == "rd":
            from .figures.fits import plot_fit
            c = cells[0]
            title = ", ".join(f"{k} = {c.summary[k]:.4g}" for k in ("mu", "mu_a", "eta", "zeta"))
            plot_fit(c.data_mode, c.s, c.fit_mode, args.plot,
                     title=f"{title}; R² = {c.summary['r2']:.3f}")
            summary["plot"] = os.path.abspath(args.plot)
        else:
            from .figures.fits import plot_cells
            summary["plot"] = plot_cells(cells, args.plot, title=f"{args.model} fits")
    if not args.json and len(cells) > 1:
        mean, sd = summary["mean"], summary["sd"]
        print(f"{len(cells)} cells, {args.model}: " + ", ".join(
            f"{k} {mean[k]:.4g} ± {sd[k]:.2g}" for k in mean
            if mean[k] is not None and sd[k] is not None))
    _emit(summary)
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    import time
    from .fitting.cells import comparison_table, compare_models, format_comparison, write_csv
    files, stores = _fit_inputs(args)
    start = time.perf_counter()
    fits = compare_models(files, stores, refine_fit=args.refine,
                          max_evaluations=args.max_evaluations, omega_bar=args.omega_bar,
                          cell=args.cell, fps=args.fps,
                          log=(lambda *_: None) if args.json else print)
    table = comparison_table(fits)
    if args.csv:
        table["csv"] = write_csv(table["cells"], args.csv)
    if args.plot:
        from .figures.fits import plot_comparison
        table["plot"] = plot_comparison(fits, args.plot, title="RD vs linear response models")
    table["wall_time_s"] = time.perf_counter() - start
    if not args.json:
        print(format_comparison(table))
    _emit(table)
    return 0


#: the rungs, fast to faithful, as the commands name them
RUNG_CHOICES = ("phase", "surrogate", "decoupled", "chemoeh")
#: the rungs whose vector env steps its swimmers as arrays in one process
ARRAY_RUNGS = ("phase", "surrogate")


def _cmd_train(args: argparse.Namespace) -> int:
    import dataclasses
    import time
    from .agents.recipes import load_recipe
    from .agents.training import SHIPPED_CONFIG, TrainConfig, train
    base = {"shipped": SHIPPED_CONFIG, "default": TrainConfig()}.get(args.config)
    if base is None:
        base = load_recipe(args.config)
    env_kwargs = dict(base.env_kwargs)
    if args.model:
        env_kwargs["model"] = args.model
    # the array vector env is the fast rungs', in this process; a mechanistic rung trains
    # on SubprocVecEnv workers, and a Dask cluster hosts single envs of any rung
    vector_env = (base.vector_env and env_kwargs.get("model") in ARRAY_RUNGS
                  and args.workers is None and args.scheduler is None)
    changes = {"env_kwargs": env_kwargs, "vector_env": vector_env, **{k: v for k, v in (
        ("total_timesteps", args.timesteps), ("n_envs", args.n_envs), ("seed", args.seed),
        ("algorithm", args.algorithm), ("warm_start_episodes", args.warm_start))
        if v is not None}}
    if args.algorithm and args.algorithm != base.algorithm and "sac" in (args.algorithm,
                                                                          base.algorithm):
        changes["hyperparams"] = {}  # PPO's rollout settings mean nothing to SAC
        changes.setdefault("warm_start_episodes", 0)
    config = dataclasses.replace(base, **changes)
    start = time.perf_counter()
    path = train(config, args.out, progress=not args.no_progress, workers=args.workers,
                 scheduler=args.scheduler)
    _emit({"model": os.path.abspath(path), "config": dataclasses.asdict(config),
           "wall_time_s": time.perf_counter() - start})
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .agents.evaluation import compare_policies, format_table, summarize_outcomes
    from .agents.training import SHIPPED_POLICY, policy_config
    policy = args.policy or SHIPPED_POLICY
    if not os.path.exists(policy):
        raise ValueError(f"policy: no trained model at {policy!r} (train one with "
                         "`flagella-gym train`)")
    config = policy_config(policy)
    if config is None:
        raise ValueError(f"policy: no config.json beside {policy!r} (use a run folder's model.zip)")
    env_kwargs = dict(config.env_kwargs, model=args.model)
    policies = {"shipped": ("sampled" if args.sample_actions else "shipped", policy),
                "scripted": ("scripted", None), "random": ("random", args.seed)}
    results = compare_policies(policies, config.env_id, env_kwargs, args.episodes, args.seed,
                               workers=args.workers, progress=not args.json,
                               scheduler=args.scheduler)
    table = {name: summarize_outcomes(out) for name, out in results.items()}
    table["shipped"]["actions"] = "sampled" if args.sample_actions else "mean"
    if not args.json:
        print(f"{config.env_id} {env_kwargs}, {args.episodes} episodes from seed {args.seed}"
              + (", the policy's actions drawn from its distribution" if args.sample_actions
                 else ""))
        print(format_table(table))
    if args.plot:
        from .figures.policy_comparison import plot_evaluation
        plot_evaluation(results, args.plot, title=f"{args.model}, {args.episodes} seeds")
    return _bench_done(f"evaluate-{args.model}", table, args)


def _cmd_fidelity_report(args: argparse.Namespace) -> int:
    from .agents.evaluation import rung_counts
    from .agents.fidelity_report import run_fidelity_report
    controllers = args.controllers.split(",") if args.controllers else None
    report = run_fidelity_report(
        [r.strip() for r in args.rungs.split(",") if r.strip()], args.episodes, args.seed,
        rung_episodes=rung_counts(filter(None, (args.rung_episodes or "").split(",")),
                                  "rung-episodes"), controllers=controllers,
        workers=args.workers, scheduler=args.scheduler, out=args.out,
        progress=not args.json, log=(lambda *_: None) if args.json else print)
    if not args.json:
        from .agents.fidelity_report import format_markdown
        print(format_markdown(report))
    return _bench_done("fidelity-report", report, args)


def _add_fit_args(p: argparse.ArgumentParser, sweep_required: bool = False) -> None:
    p.add_argument("data", nargs="+", metavar="DATA",
                   help="waveforms (.npz/.csv/.mat), first-mode files, or folders of them; "
                   "layouts in flagella_gym/analysis/waveforms.py")
    p.add_argument("--sweep", action="append", required=sweep_required, metavar="STORE",
                   help="store of an RD sweep; repeat for several (e.g. μ = 10 and 100): the "
                   "best over all is taken")
    p.add_argument("--refine", action="store_true",
                   help="RD: Nelder–Mead over μa, η, ζ from the grid best (never worse)")
    p.add_argument("--max-evaluations", type=int, default=30,
                   help="RD refinement: simulations per cell (default 30)")
    p.add_argument("--omega-bar", type=float, help="linear models: ω̄ = ξn ω L⁴/κ of every "
                   "cell (default: the file's omega_bar, else fitted in [1, 1e4])")
    p.add_argument("--cell", type=int, default=0, help="MAT cell array index (0-based)")
    p.add_argument("--fps", type=float, default=90.0, help="MAT frame rate (frames/s)")
    p.add_argument("--json", action="store_true", help="print only the JSON summary")
    p.add_argument("--csv", help="write the per-cell table to this CSV")
    p.add_argument("--plot", help="write data vs fit modes (and parameters) to this PNG")


# -- the phase rung: table building and its benchmarks ------------------------------------
def _cmd_phase_tables(args: argparse.Namespace) -> int:
    from .phase import TableSpec, build_tables
    from .phase.cache import SHIPPED_TABLES
    from .phase.table_spec import SHIPPED_SPECS
    if args.ship:
        # a shipped table is built from its spec exactly (the grid flags are ignored)
        spec, out = SHIPPED_SPECS[args.ship](), str(SHIPPED_TABLES[args.ship])
    else:
        visc = None if args.viscosity_model == "none" else args.viscosity_model
        spec = TableSpec(model=args.model, points=args.points,
                         activity_span=args.activity_span, viscosity_span=args.viscosity_span,
                         max_curvature=args.max_curvature, n_activity=args.n_activity,
                         n_asymmetry=args.n_asymmetry, n_viscosity=args.n_viscosity,
                         phases=args.phases, viscosity_model=visc,
                         relaxation=tuple(args.relaxation),
                         phase_relaxation=tuple(args.phase_relaxation),
                         falling_relaxation=(None if args.falling_relaxation is None
                                             else tuple(args.falling_relaxation)))
        out = args.out
    _emit(build_tables(spec, args.store, out, scheduler=args.scheduler, workers=args.workers,
                       progress=not args.no_progress,
                       log=(lambda *_: None) if args.json else print))
    return 0


def _cmd_surrogate_build(args: argparse.Namespace) -> int:
    from .surrogate.build import build_surrogate
    from .surrogate.spec import SurrogateSpec
    from .surrogate.weights import DEFAULT_WEIGHTS
    if args.ship:
        spec, out = SurrogateSpec(), str(DEFAULT_WEIGHTS)   # the shipped one, from its spec
    elif not args.out:
        raise ValueError("--out is required (or --ship to build the shipped surrogate)")
    else:
        spec = SurrogateSpec(**{name: getattr(args, name) for name in SURROGATE_FLAGS})
        out = args.out
    _emit(build_surrogate(spec, args.store, out, scheduler=args.scheduler,
                          workers=args.workers, log=(lambda *_: None) if args.json else print))
    return 0


#: SurrogateSpec fields the surrogate-build command takes as flags (the rest: the defaults)
SURROGATE_FLAGS = ("activity_span", "max_curvature", "points", "latent", "width", "sequences",
                   "validation", "iterations", "seed")


def _surrogate_build_args(sb: argparse.ArgumentParser) -> None:
    from .surrogate.spec import SurrogateSpec
    d = SurrogateSpec()    # the defaults build the shipped surrogate
    sb.add_argument("--store", required=True, help="sweep store folder for the decoupled "
                    "switch data (resumes if present)")
    sb.add_argument("--out", help="weights file (.npz)")
    sb.add_argument("--ship", action="store_true", help="build the shipped surrogate from its "
                    "own spec into the package (the other flags are ignored)")
    for name in SURROGATE_FLAGS:
        kind = float if isinstance(getattr(d, name), float) else int
        sb.add_argument("--" + name.replace("_", "-"), type=kind, default=getattr(d, name))
    sb.add_argument("--workers", type=int, default=1, help="worker processes for the data")
    sb.add_argument("--scheduler", help="address of a running Dask scheduler instead")
    _add_json(sb, "summary")
    sb.set_defaults(func=_cmd_surrogate_build)


def _cmd_bench_fidelity(args: argparse.Namespace) -> int:
    from .bench.fidelity import run_fidelity_bench
    return _bench_done("fidelity", run_fidelity_bench(
        sequences=args.sequences, hold=args.hold, duration=args.duration,
        chemoeh_sequences=args.chemoeh, seed=args.seed, table=args.table,
        self_delay=args.self_delay, viscosity_sequences=args.viscosity_sequences,
        viscosity_hold=args.viscosity_hold, surrogate=args.surrogate,
        surrogate_rung=not args.no_surrogate,
        log=(lambda *_: None) if args.json else print), args)


def _cmd_bench_phase(args: argparse.Namespace) -> int:
    from .bench.fidelity import run_phase_speed_bench
    return _bench_done("phase", run_phase_speed_bench(
        swimmers=args.swimmers, dt=args.dt, table=args.table,
        log=(lambda *_: None) if args.json else print), args)


def _cmd_wellposedness(args: argparse.Namespace) -> int:
    import json as _json

    from .bench.wellposedness import build_map
    from .figures.wellposedness_map import plot_map
    data = build_map(args.store, models=tuple(args.models), workers=args.workers,
                     log=(lambda *_: None) if args.json else print)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        _json.dump(data, f, indent=1)
    if args.plot:
        plot_map(data, args.plot)
    _emit({"out": os.path.abspath(args.out), "plot": args.plot,
           "failures": {m: sum(c["failures"] for c in data["stress"][m]) for m in data["stress"]},
           "constant_failed": {m: sum(r["status"] != "completed" for r in rows)
                               for m, rows in data["constant"].items()}})
    return 0


def _wellposedness_args(w: argparse.ArgumentParser) -> None:
    w.add_argument("--store", required=True, help="folder for the sweeps and stress cases "
                   "(a rerun resumes)")
    w.add_argument("--out", default="wellposedness.json", help="the map's JSON")
    w.add_argument("--plot", help="PNG of the constant-control map")
    w.add_argument("--models", nargs="+", choices=("decoupled", "chemoeh"),
                   default=["decoupled", "chemoeh"])
    w.add_argument("--workers", type=int, default=1, help="sweep workers")
    _add_json(w, "summary")
    w.set_defaults(func=_cmd_wellposedness)


def _phase_tables_args(pt: argparse.ArgumentParser) -> None:
    from .phase.table_spec import default_spec
    d = default_spec()   # the defaults build the shipped table
    pt.add_argument("--store", required=True, help="sweep store folder (resumes if present)")
    pt.add_argument("--out", help="table file (.npz; default: the cache folder)")
    from .phase.table_spec import SHIPPED_SPECS
    pt.add_argument("--ship", nargs="?", const="bull-sperm", choices=tuple(SHIPPED_SPECS),
                    help="build a shipped table from its own spec into the package "
                    "(default bull-sperm; bull-sperm-viscosity: chemoEH's cycles over Sp "
                    "1/8-8); the grid flags are ignored")
    pt.add_argument("--model", choices=("decoupled", "chemoeh"), default=d.model)
    pt.add_argument("--viscosity-model", choices=("chemoeh", "decoupled", "none"),
                    default=d.viscosity_model or "none",
                    help="model of the viscosity axis' change with Sp (none: a table whose "
                    "viscosity axis is the table model's own; with --n-viscosity 1, no axis)")
    for name in ("points", "n_activity", "n_asymmetry", "n_viscosity", "phases"):
        pt.add_argument("--" + name.replace("_", "-"), type=int, default=getattr(d, name))
    for name in ("activity_span", "viscosity_span", "max_curvature"):
        pt.add_argument("--" + name.replace("_", "-"), type=float, default=getattr(d, name))
    for name in ("relaxation", "phase_relaxation"):
        pt.add_argument("--" + name.replace("_", "-"), type=float, nargs=3,
                        default=list(getattr(d, name)), metavar=("ACTIVITY", "ASYMMETRY",
                                                                  "VISCOSITY"),
                        help="the phase model's transient constants per axis (τ)")
    pt.add_argument("--falling-relaxation", type=float, nargs=3, default=None,
                    metavar=("ACTIVITY", "ASYMMETRY", "VISCOSITY"),
                    help="their values while a control falls (default: the same both ways)")
    pt.add_argument("--workers", type=int, default=1, help="worker processes")
    pt.add_argument("--scheduler", help="address of a running Dask scheduler instead")
    pt.add_argument("--no-progress", action="store_true")
    _add_json(pt, "summary")
    pt.set_defaults(func=_cmd_phase_tables)


def _add_phase_bench_args(bench_kinds) -> None:
    """``bench fidelity`` and ``bench phase``: the phase rung's benches."""
    bf = bench_kinds.add_parser("fidelity", help="the fast rungs (surrogate, phase) vs the "
                                "decoupled (and chemoEH) model: constant controls off the "
                                "grid, random sequences")
    _add_json(bf)
    _add_save(bf)
    bf.add_argument("--sequences", type=int, default=20, help="random control sequences")
    bf.add_argument("--hold", type=float, default=2.0, help="τ each control is held")
    bf.add_argument("--duration", type=float, default=100.0, help="τ per sequence")
    bf.add_argument("--chemoeh", type=int, default=3, help="sequences also run on chemoEH")
    bf.add_argument("--seed", type=int, default=1000, help="first held-out sequence seed")
    bf.add_argument("--table", help="table file (default: the shipped table)")
    bf.add_argument("--surrogate", help="surrogate weights file (default: the shipped one)")
    bf.add_argument("--no-surrogate", action="store_true",
                    help="leave the surrogate out (the phase rung's figures on top)")
    bf.add_argument("--viscosity-sequences", type=int, default=10,
                    help="random viscosity sequences against chemoEH on the shipped chemoEH "
                    "viscosity table (beyond the decoupling region; 0 skips that section)")
    bf.add_argument("--viscosity-hold", type=float, default=4.0,
                    help="τ each viscosity action is held there")
    bf.add_argument("--self-delay", type=float, default=0.01,
                    help="also run the decoupled model this fraction of a period late against "
                         "itself (its own predictability; 0: skip)")
    bf.set_defaults(func=_cmd_bench_fidelity)
    bp = bench_kinds.add_parser("phase", help="phase model steps/s at N = 1 and N swimmers vs "
                                "the decoupled model")
    _add_json(bp)
    _add_save(bp)
    bp.add_argument("--swimmers", type=int, default=1024)
    bp.add_argument("--dt", type=float, default=0.5, help="τ per step (control interval)")
    bp.add_argument("--table", help="table file (default: the shipped table)")
    bp.set_defaults(func=_cmd_bench_phase)


def _add_save(p: argparse.ArgumentParser) -> None:
    p.add_argument("--save", nargs="?", const=os.path.join("docs", "benchmarks"), metavar="DIR",
                   help="also save the JSON report, with the commit, date and machine, for "
                        "`bench report` (default folder docs/benchmarks)")


def _add_episode_workers(p: argparse.ArgumentParser) -> None:
    """Where a command's episodes run (``compare_policies``): ``--workers`` or ``--scheduler``."""
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=os.cpu_count() or 1, metavar="N",
                       help="episodes spread over N processes (an embedded Dask cluster when "
                       "N > 1; default: the cores); outcomes do not depend on N")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="spread the episodes over a running Dask scheduler's workers")


def _add_repeats(p: argparse.ArgumentParser, default: int, what: str) -> None:
    p.add_argument("--repeats", type=int, default=default, help=what)


def _add_json(p: argparse.ArgumentParser, what: str = "report") -> None:
    p.add_argument("--json", action="store_true", help=f"print only the JSON {what}")


# -- one function per command: the arguments it takes ---------------------------------------
# A command's arguments are built only when that command runs (build_parser): the top-level
# help and every other command then start without importing the models, numba or xarray.
def _simulate_args(sim: argparse.ArgumentParser) -> None:
    from .models import get_model, model_names
    sim_models = sim.add_subparsers(dest="model", required=True)
    for name in model_names():
        model = get_model(name)
        model_parser = sim_models.add_parser(name, help=model.summary)
        _add_model_args(model_parser, model.params_type)
        _add_run_args(model_parser)
        model_parser.set_defaults(func=_cmd_simulate)


def _bench_args(bench: argparse.ArgumentParser) -> None:
    bench_kinds = bench.add_subparsers(dest="kind", required=True)
    brd = bench_kinds.add_parser("rd", help="RD solver (BDF and IDA) vs the notebook formulation")
    _add_json(brd)
    _add_save(brd)
    brd.add_argument("--sample", type=int, default=10, help="paper-grid runs to sample")
    brd.add_argument("--seed", type=int, default=0)
    brd.add_argument("--t-end", type=float, default=100.0)
    brd.add_argument("--baseline-budget", type=float, default=60.0,
                     help="wall-clock seconds a baseline grid run may take")
    brd.set_defaults(func=_cmd_bench)
    bsw = bench_kinds.add_parser("swimmer", help="chemoEH, decoupled and RD cost of one run")
    _add_json(bsw)
    _add_save(bsw)
    bsw.add_argument("--t-end", type=float, default=60.0)
    _add_repeats(bsw, 5, "interleaved rounds of the three models on BDF (medians reported)")
    bsw.set_defaults(func=_cmd_bench_swimmer)
    benv = bench_kinds.add_parser("env", help="env steps/s and overhead over the raw solver")
    _add_json(benv)
    _add_save(benv)
    benv.add_argument("--steps", type=int, default=100)
    _add_repeats(benv, 3, "interleaved env and raw-solver runs per model (median reported)")
    benv.set_defaults(func=_cmd_bench_env)

    bsweep = bench_kinds.add_parser("sweep", help="paper-grid sample on Dask, 1 and 2 workers")
    _add_json(bsweep)
    _add_save(bsweep)
    bsweep.add_argument("--sample", type=int, default=None,
                        help="paper-grid runs per measurement (default 48: in a smaller sample "
                             "one run can be half the work, which caps the 2-worker speedup)")
    bsweep.add_argument("--seed", type=int, default=0)
    _add_repeats(bsweep, 3, "rounds of 1 and 2 workers in turn (default 3)")
    bsweep.add_argument("--early-stop", type=int, default=0, metavar="RUNS",
                        help="also measure the opt-in early stop on RUNS other grid runs "
                        "(cost ratio, R² of the modes against 100 τ; key early_stop)")
    bsweep.set_defaults(func=_cmd_bench_sweep)

    broll = bench_kinds.add_parser("rollouts", help="SB3 rollouts on Dask workers (DaskVecEnv), "
                                   "1 and 2 workers, against SubprocVecEnv")
    _add_json(broll)
    _add_save(broll)
    broll.add_argument("--envs", type=int, default=16, help="decoupled envs in the vector env")
    broll.add_argument("--steps", type=int, default=50, help="lock steps per round")
    _add_repeats(broll, 3, "interleaved rounds of the three vector envs (medians reported)")
    broll.set_defaults(func=_cmd_bench_rollouts)

    bcli = bench_kinds.add_parser("cli", help="start-up cost of the command line: --help, a "
                                  "0.1 τ simulate, import flagella_gym (fresh processes)")
    _add_json(bcli)
    _add_save(bcli)
    _add_repeats(bcli, 5, "fresh processes per command, interleaved (median reported)")
    bcli.set_defaults(func=_cmd_bench_cli)

    _add_phase_bench_args(bench_kinds)

    brep = bench_kinds.add_parser("report", help="write the benchmarks page from the results "
                                  "the benches saved with --save")
    brep.add_argument("--out", default=os.path.join("docs", "benchmarks.md"),
                      help="the page to write (default docs/benchmarks.md)")
    brep.add_argument("--results", default=os.path.join("docs", "benchmarks"),
                      help="folder of saved results (default docs/benchmarks)")
    brep.set_defaults(func=_cmd_bench_report)


def _sweep_args(sweep: argparse.ArgumentParser) -> None:
    sweep.add_argument("spec", help="TOML spec, or a preset: paper-mu10, paper-mu100")
    sweep.add_argument("--out", required=True, help="store folder (resumes if present)")
    sweep.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                       help="worker processes of the embedded cluster")
    sweep.add_argument("--scheduler", help="address of a running Dask scheduler instead")
    sweep.add_argument("--output", choices=("mode", "arrays"),
                       help="store fundamental modes + measures (default) or full arrays")
    sweep.add_argument("--no-progress", action="store_true")
    sweep.set_defaults(func=_cmd_sweep)


def _plot_args(plot: argparse.ArgumentParser) -> None:
    plot.add_argument("result", help="netCDF file written by simulate --out")
    plot.add_argument("--out", required=True, help="PNG to write")
    plot.set_defaults(func=_cmd_plot)


def _parameters_args(params: argparse.ArgumentParser) -> None:
    params.set_defaults(func=_cmd_parameters)


def _view_args(view: argparse.ArgumentParser) -> None:
    view.add_argument("file", help=".rrd file written by simulate --rerun, demo or RecordEpisode")
    view.set_defaults(func=_cmd_view)


def _fit_command_args(fitp: argparse.ArgumentParser) -> None:
    _add_fit_args(fitp)
    fitp.add_argument("--model", choices=("rd", "linear-sliding", "linear-curvature"),
                      default="rd", help="RD sweep fit (default) or a linear response model "
                      "(Sartori et al. 2016; docs/linear-models.md)")
    fitp.set_defaults(func=_cmd_fit)


def _compare_args(cmp_: argparse.ArgumentParser) -> None:
    _add_fit_args(cmp_, sweep_required=True)
    cmp_.set_defaults(func=_cmd_compare)


def _train_args(tr: argparse.ArgumentParser) -> None:
    tr.add_argument("--out", default="runs/chemotaxis-ppo", help="run folder (resumes if present)")
    tr.add_argument("--config", default="shipped", metavar="RECIPE",
                    help="a recipe file in rl-zoo3's layout (agents/*.yml), or 'shipped' (the "
                         "shipped policy's recipe, agents/chemotaxis-ppo.yml; default) or "
                         "'default' (agents/chemotaxis-decoupled-ppo.yml); the options below "
                         "override it")
    tr.add_argument("--model", choices=RUNG_CHOICES,
                    help="swimmer model (the rung trained on)")
    tr.add_argument("--algorithm", choices=("ppo", "sac", "ppo_lstm"),
                    help="ppo_lstm: sb3-contrib's RecurrentPPO (rl-zoo3's name for it)")
    tr.add_argument("--timesteps", type=int, help="total env steps")
    tr.add_argument("--n-envs", type=int, help="envs: swimmers of the vector env, or "
                    "SubprocVecEnv workers (shipped: 64 phase swimmers in one vector env)")
    tr.add_argument("--seed", type=int)
    tr.add_argument("--warm-start", type=int, metavar="EPISODES",
                    help="scripted-controller episodes to clone before PPO (shipped: 0, from scratch)")
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    where = tr.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="put the envs on an embedded Dask cluster of N worker processes "
                       "(default: SubprocVecEnv, or the phase rung's array env)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="put the envs on the workers "
                       "of a running Dask scheduler (e.g. dask-jobqueue on SLURM)")
    tr.set_defaults(func=_cmd_train)


def _evaluate_args(ev: argparse.ArgumentParser) -> None:
    ev.add_argument("--episodes", type=int, default=50)
    ev.add_argument("--seed", type=int, default=10_000, help="first seed (held out: training "
                    "uses seeds below 10000)")
    ev.add_argument("--model", choices=RUNG_CHOICES, default="decoupled",
                    help="the rung to evaluate on (any: a policy runs unchanged on each)")
    ev.add_argument("--policy", help="a trained model.zip (default: the shipped policy)")
    ev.add_argument("--sample-actions", action="store_true",
                    help="draw the policy's actions from its distribution, as in training "
                    "(seeded per episode), instead of playing its mean action")
    _add_episode_workers(ev)
    ev.add_argument("--plot", help="write a PNG of the comparison")
    _add_json(ev, "table")
    _add_save(ev)
    ev.set_defaults(func=_cmd_evaluate)


def _fidelity_report_args(fr: argparse.ArgumentParser) -> None:
    fr.add_argument("--rungs", default="phase,decoupled",
                    help="comma-separated rungs to compare, from phase, surrogate, decoupled, "
                    "chemoeh "
                    "(default phase,decoupled)")
    fr.add_argument("--episodes", type=int, default=30,
                    help="held-out seeds per controller and rung (default 30)")
    fr.add_argument("--rung-episodes", metavar="RUNG=N[,...]",
                    help="other seed counts for some rungs, e.g. chemoeh=10; each pair is "
                    "judged on the seeds both ran")
    fr.add_argument("--seed", type=int, default=10_000, help="first seed (default 10000, "
                    "held out: training uses seeds below it)")
    fr.add_argument("--controllers", help="comma-separated subset of the panel (default: "
                    "all; the names are flagella_gym.agents.fidelity_report.panel()'s)")
    fr.add_argument("--out", help="folder for episodes.jsonl (a rerun resumes from it), "
                    "fidelity.json, fidelity.md and fidelity.png")
    _add_episode_workers(fr)
    _add_save(fr)
    _add_json(fr)
    fr.set_defaults(func=_cmd_fidelity_report)


def _demo_args(demo: argparse.ArgumentParser) -> None:
    demo.add_argument("--out", default="demo-output", help="folder for the outputs")
    demo.add_argument("--model", choices=("decoupled", "chemoeh"), default="decoupled")
    demo.add_argument("--seed", type=int, default=10_000)
    demo.set_defaults(func=_cmd_demo)


#: Every command: (name, one-line help, the function that adds its arguments).
COMMANDS: tuple[tuple[str, str, Callable[[argparse.ArgumentParser], None]], ...] = (
    ("simulate", "simulate a model and print a JSON summary", _simulate_args),
    ("bench", "benchmarks against in-run baselines", _bench_args),
    ("sweep", "a parameter grid on Dask, resumable", _sweep_args),
    ("plot", "kymographs and beat cycle of a saved result", _plot_args),
    ("parameters", "every declared parameter: meaning, unit, valid range, default (Markdown; "
     "docs/parameters.md is its output)", _parameters_args),
    ("view", "open a .rrd recording in the rerun viewer", _view_args),
    ("fit", "fit measured beats: RD (rank sweeps by R², refine) or a linear response model; "
     "one cell or a table of several", _fit_command_args),
    ("compare", "RD vs linear sliding and curvature control: mean ± sd of R² over cells "
     "(paper Fig. 7)", _compare_args),
    ("train", "train an SB3 agent (PPO by default) on Chemotaxis-v0", _train_args),
    ("evaluate", "shipped policy vs scripted vs random, same seeds", _evaluate_args),
    ("fidelity-report", "a panel of controllers on paired seeds on each rung: success, "
     "return and how the rungs rank them (SRCC, MMRV)", _fidelity_report_args),
    ("demo", "the main job: a recorded, drawn chemotaxis episode", _demo_args),
    ("phase-tables", "build the phase model's limit-cycle tables (Dask, resumable per grid "
     "point)", _phase_tables_args),
    ("surrogate-build", "train the learned surrogate of the decoupled swimmer on its own "
     "switch responses (data on Dask, resumable per sequence)", _surrogate_build_args),
    ("wellposedness", "map where the mechanistic models are well posed and affordable over "
     "the env controls (sweep + bang-bang stress)", _wellposedness_args),
)


def _command_in(argv: Sequence[str]) -> str:
    """The command named in ``argv`` (its first word that is a command's name), or '' (then
    only the commands are listed, and argparse reports an unknown one)."""
    names = {name for name, _, _ in COMMANDS}
    return next((a for a in argv if a in names), "")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser: every command's arguments (``command=None``), or only those of
    ``command`` (the others listed with their help, as :func:`main` builds it)."""
    parser = argparse.ArgumentParser(prog="flagella-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, help_, add_args in COMMANDS:
        p = sub.add_parser(name, help=help_)
        if command is None or command == name:
            add_args(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flagella-gym`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(_command_in(argv)).parse_args(argv)
    args.argv = argv    # what a saved result says it ran
    try:
        return args.func(args)
    except ValueError as exc:  # bad input: say which parameter or file and why, no traceback
        message = " ".join(line.strip() for line in str(exc).splitlines())
    except OSError as exc:     # a file that cannot be read or written
        message = f"{exc.filename or ''}: {exc.strerror or exc}".lstrip(": ")
    print(f"flagella-gym: error: {message}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
