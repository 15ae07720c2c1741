"""Command line: ``flagella-gym simulate | bench | plot | demo``.

Every command that computes something prints a JSON summary as its last stdout line.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import Sequence

__all__ = ["main"]


def _json_default(value):
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def _emit(summary: dict) -> None:
    """Print ``summary`` as one JSON line (NaN becomes null)."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v
    print(json.dumps(clean(summary), default=_json_default), flush=True)


def _add_motor_args(p: argparse.ArgumentParser) -> None:
    from .parameters import PRESETS
    p.add_argument("--preset", choices=sorted(PRESETS), default="bull-sperm",
                   help="start from a named parameter set (default: bull-sperm)")
    p.add_argument("--mu", type=float, help="shear/bending stiffness ratio μ")
    p.add_argument("--mu-a", type=float, help="motor activity μa")
    p.add_argument("--eta", type=float, help="attachment rate η, in (0, 1)")
    p.add_argument("--zeta", type=float, help="motor drag ζ")
    p.add_argument("--f-star", type=float, help="detachment force ratio f* (default 2)")
    p.add_argument("--lam", type=float, help="internal shear friction λ (default 0)")
    p.add_argument("--curvature", type=float, help="static curvature C (default 0)")
    p.add_argument("--no-feedback", action="store_true",
                   help="constant detachment rate (switch sliding control off)")


def _add_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--t-end", type=float, default=100.0, help="simulated time, τ (default 100)")
    p.add_argument("--points", type=int, default=101, help="arclength points (default 101)")
    p.add_argument("--rtol", type=float, default=1e-6, help="IDA relative tolerance")
    p.add_argument("--save-every", type=float, default=0.01, help="output interval, τ")
    p.add_argument("--out", help="write the result to this netCDF file")
    p.add_argument("--plot", help="also write kymographs to this PNG")


def _motor_params(args: argparse.Namespace):
    from .parameters import preset
    changes = {k: getattr(args, k) for k in
               ("mu", "mu_a", "eta", "zeta", "f_star", "lam", "curvature")
               if getattr(args, k) is not None}
    if args.no_feedback:
        changes["feedback"] = False
    return preset(args.preset, **changes)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .analysis import summarize
    from .plotting import plot_result
    from .results import save
    from .simulation import SolverOptions, simulate_rd
    params = _motor_params(args)
    options = SolverOptions(points=args.points, rtol=args.rtol)
    ds = simulate_rd(params, args.t_end, options=options, save_every=args.save_every)
    summary = summarize(ds)
    if args.out:
        save(ds, args.out)
        summary["out"] = os.path.abspath(args.out)
    if args.plot:
        plot_result(ds, args.plot)
        summary["plot"] = os.path.abspath(args.plot)
    _emit(summary)
    return 0 if ds.attrs["status"] == "completed" else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench.rd import run_rd_bench
    log = (lambda *_: None) if args.json else print
    report = run_rd_bench(sample=args.sample, seed=args.seed, t_end=args.t_end,
                          baseline_budget_s=args.baseline_budget, log=log)
    if not args.json:
        report = {k: v for k, v in report.items() if k != "grid_sample"} | {
            "grid_sample": {k: v for k, v in report["grid_sample"].items() if k != "runs"}}
    _emit(report)
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from .plotting import plot_result
    from .results import load
    plot_result(load(args.result), args.out)
    _emit({"plot": os.path.abspath(args.out)})
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .analysis import summarize
    from .parameters import preset
    from .plotting import plot_result
    from .results import save
    from .simulation import simulate_rd
    os.makedirs(args.out, exist_ok=True)
    print("RD beat at the bull-sperm set (μ 100, μa 2000, η 0.34, ζ 0.6), "
          f"{args.t_end:g} τ from the paper's initial perturbation ...", flush=True)
    ds = simulate_rd(preset("bull-sperm"), args.t_end)
    nc, png = os.path.join(args.out, "demo_rd.nc"), os.path.join(args.out, "demo_rd.png")
    save(ds, nc)
    plot_result(ds, png)
    summary = summarize(ds) | {"out": os.path.abspath(nc), "plot": os.path.abspath(png)}
    print(f"period {summary['period']:.3f} τ, tip amplitude {summary['tip_amplitude']:.3f} rad, "
          f"wave {summary['wave_direction']}, {summary['solver'].get('steps', '?')} IDA steps "
          f"in {summary['wall_time_s']:.1f} s; wrote {nc} and {png}", flush=True)
    _emit(summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flagella-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="simulate a model and print a JSON summary")
    sim_models = sim.add_subparsers(dest="model", required=True)
    rd_parser = sim_models.add_parser("rd", help="RD beat model (head frame)")
    _add_motor_args(rd_parser)
    _add_run_args(rd_parser)
    rd_parser.set_defaults(func=_cmd_simulate)

    bench = sub.add_parser("bench", help="benchmarks against in-run baselines")
    bench_kinds = bench.add_subparsers(dest="kind", required=True)
    brd = bench_kinds.add_parser("rd", help="IDA RD solver vs the notebook formulation")
    brd.add_argument("--json", action="store_true", help="print only the JSON report")
    brd.add_argument("--sample", type=int, default=10, help="paper-grid runs to sample")
    brd.add_argument("--seed", type=int, default=0)
    brd.add_argument("--t-end", type=float, default=100.0)
    brd.add_argument("--baseline-budget", type=float, default=60.0,
                     help="wall-clock seconds a baseline grid run may take")
    brd.set_defaults(func=_cmd_bench)

    plot = sub.add_parser("plot", help="kymographs and beat cycle of a saved result")
    plot.add_argument("result", help="netCDF file written by simulate --out")
    plot.add_argument("--out", required=True, help="PNG to write")
    plot.set_defaults(func=_cmd_plot)

    demo = sub.add_parser("demo", help="the main job: simulate, summarise, draw")
    demo.add_argument("--out", default="demo-output", help="folder for the outputs")
    demo.add_argument("--t-end", type=float, default=100.0)
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flagella-gym`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:  # bad input: say which parameter and why, no traceback
        print(f"flagella-gym: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
