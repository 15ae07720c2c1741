"""``flagella-gym bench fidelity`` and ``bench phase``: the fast rungs (the phase model, the
surrogate) against the model they stand for, and the phase model's speed.

Fidelity (worst case over the cases run, never the mean):

1. constant controls at grid-cell centres (off the table grid): mean speed (relative error),
   mean turning rate (absolute error, rad/τ; relative where |rate| ≥ 0.01 rad/τ) and γ at 8
   sensors (R² after phase alignment) against the decoupled limit cycle;
2. ``sequences`` random piecewise-constant controls (uniform in [-1, 1] on the table's axes),
   held ``hold`` τ for ``duration`` τ, seeds ``seed`` … (held out: the model's constants were
   not fitted on them), same start (base-cycle snapshot k ↔ φ = k/16, same pose) on both:
   end-position error relative to the start over the path length, and heading error;
3. the same for the first ``chemoeh_sequences`` seeds against chemoEH, beside the
   decoupled-vs-chemoEH gap;
   (the decoupled model does not depend on Sp: sequences 2-3 switch activity and asymmetry
   only, as before the viscosity axis existed); 1-2 are played by both fast rungs, the phase
   model and the surrogate (:mod:`flagella_gym.surrogate.fidelity_cases`), on the same
   cases, and the top-level keys are :data:`FAST_RUNG`'s; 3, 3b, 4 and 7 are the phase
   rung's (``chemoeh``, ``viscosity``, ``long_hold``, ``beyond_decoupling``);
3b. with a viscosity axis (``TableSpec.viscosity_model``): constant controls at cell centres
   (a, c) × v ∈ {-1, -0.5, 0.5, 1} against chemoEH (speed, turning, γ R²), the same cells at
   v = 0 against chemoEH (the decoupled-vs-chemoEH gap the axis carries), and the first
   ``chemoeh_sequences`` seeds with all three axes switched, against chemoEH;
4. ``long_sequences`` sequences with controls held ``long_hold`` τ (where the rung is valid);
5. statistics over the sequences, not path by path (what a rung that cannot follow each path
   can still get right): mean path length and net displacement, the spread of the heading
   change over ``window`` τ windows and the RMS turning rate over each hold, as signed
   relative errors against the reference's (``path_length_rel_err``,
   ``net_displacement_rel_err``, ``heading_sd_rel_err``, ``rms_turn_rate_rel_err``), and the
   median and 90th percentile of the pathwise errors (``median_path_rel_err``,
   ``median_heading_err``, ``p90_path_rel_err``, ``p90_heading_err``);
6. the reference's own predictability: the decoupled model on the same sequences started
   ``self_delay`` of a period later, against itself (what worst case a reduced model can hope
   for; 0 skips it);
7. beyond the decoupling region (``beyond_decoupling``, when the shipped chemoEH viscosity
   table exists and ``viscosity_sequences`` > 0): that table against chemoEH at constant Sp 3,
   5 and 8 (speed, turning, γ R²), at every cell centre past Sp 2 (the knee where the speed
   falls fivefold), and under random viscosity actions held ``viscosity_hold`` τ for
   ``duration`` τ (end-position error over the path, heading error, mean net displacement).

Speed: raw model steps per second (``dt`` τ each) at N = 1 and N = ``swimmers``, with the
decoupled :class:`~flagella_gym.simulation.Simulation` measured in the same run as the baseline.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numba
import numpy as np

from ..phase import fidelity_cases as F
from ..phase.cache import SHIPPED_TABLES, default_tables
from ..phase.swimmer import PhaseSwimmers
from ..phase.table import PhaseTables, load_tables
from ..simulation.driver import Simulation
from ..simulation.limit_cycle import limit_cycle
from ..surrogate import fidelity_cases as S
from ..surrogate.weights import default_weights, load_weights

__all__ = ["run_fidelity_bench", "run_phase_speed_bench", "sequence_start",
           "motion_statistics", "distribution_report"]


def _tables(table: str | None) -> PhaseTables:
    return load_tables(table) if table else default_tables()


def _offgrid_controls(tables: PhaseTables) -> list[np.ndarray]:
    """Cell centres at the corners and the middle of the grid (v = 0)."""
    s = tables.spec
    da = 2.0 / (s.n_activity - 1) if s.n_activity > 1 else 0.0
    dc = 2.0 / (s.n_asymmetry - 1) if s.n_asymmetry > 1 else 0.0
    a_lo, a_hi, c_lo, c_hi = -1 + da / 2, 1 - da / 2, -1 + dc / 2, 1 - dc / 2
    points = [(a_lo, c_lo), (a_hi, c_hi), (a_lo, c_hi), (a_hi, c_lo), (da / 2, dc / 2),
              (-da / 2, 0.0), (da / 2, 0.5 + dc / 2)]
    return [np.array([a, c, 0.0]) for a, c in points]


def sequence_start(seed: int) -> tuple[int, float]:
    """Snapshot index and head angle of a sequence (drawn as the env's reset would)."""
    rng = np.random.default_rng([seed, 16])
    return int(rng.integers(16)), float(rng.uniform(-np.pi, np.pi))


#: controls switched by the sequences against the decoupled model (it does not depend on Sp)
PLANE = (True, True, False)

#: the rung the report's top-level keys describe: the one the README recommends for the
#: promise in distribution (docs/surrogate.md)
FAST_RUNG = "surrogate"


def _axes(tables: PhaseTables, use: tuple[bool, bool, bool] = PLANE) -> tuple[bool, ...]:
    """The table's axes (activity, asymmetry, viscosity) with more than one point, among
    ``use``."""
    return tuple(bool(n > 1 and u) for n, u in zip(tables.velocity.shape[:3], use))


def _viscosity_controls(tables: PhaseTables) -> list[np.ndarray]:
    """Three cell centres (a, c) (middle, two corners) × v ∈ {-1, -0.5, 0.5, 1}."""
    cells = [u[:2] for u in _offgrid_controls(tables)]
    return [np.array([*cells[k], v]) for k in (4, 2, 3) for v in (-1.0, -0.5, 0.5, 1.0)]


def _sequences(tables, seeds, hold, duration, model, log, reference=None,
               use: tuple[bool, bool, bool] = PLANE) -> list[dict]:
    axes = _axes(tables, use)
    steps = max(1, round(duration / hold))   # a hold longer than the run: one hold
    out = []
    for i, sd in enumerate(seeds):
        ctrl = F.random_controls(sd, steps, axes)
        snap, heading = sequence_start(sd)
        r = F.sequence_case(tables, ctrl, hold=hold, snapshot=snap, heading=heading,
                            model=model, reference=None if reference is None else reference[i])
        out.append(r)
        log(f"  {model} seed {sd}: path {r['path_length']:.2f} L, end error "
            f"{r['path_rel_err']:.3f} of the path, heading error {r['heading_err']:.3f} rad")
    return out


_gap = F.path_gap


def motion_statistics(seq: list[dict], hold: float, window: float) -> dict:
    """Motion statistics over the sequences ``seq`` (:func:`~..phase.fidelity_cases.sequence_case`
    results: ``ref`` and ``phase`` poses and heads at every switch), for the reference and the
    phase model: mean path length and net displacement (L), the sd of the heading change over
    ``window`` τ windows (rad) and the RMS turning rate over each hold (rad/τ); and the sd of
    the windows' difference between the two (rad)."""
    n = max(1, round(window / hold))

    def turns(poses: np.ndarray, every: int) -> np.ndarray:
        return np.diff(poses[::every, 2])

    def sd(x: np.ndarray) -> float:
        return float(np.std(x)) if x.size else float("nan")

    out = {"window": n * hold}
    windows = {}
    for name in ("ref", "phase"):
        heads = [r[name]["heads"] for r in seq]
        out[f"path_length_{name}"] = float(np.mean(
            [np.sum(np.hypot(*np.diff(h, axis=0).T)) for h in heads]))
        out[f"displacement_{name}"] = float(np.mean([np.hypot(*(h[-1] - h[0])) for h in heads]))
        windows[name] = [turns(r[name]["poses"], n) for r in seq]
        out[f"turn_sd_{name}"] = sd(np.concatenate(windows[name]))
        out[f"rms_turn_rate_{name}"] = float(np.sqrt(np.mean(np.concatenate(
            [turns(r[name]["poses"], 1) / hold for r in seq]) ** 2)))
    out["turn_diff_sd"] = sd(np.concatenate(
        [p - r for p, r in zip(windows["phase"], windows["ref"])]))
    return out


#: report key -> statistic: the phase model's motion statistics against the reference's, as
#: signed relative errors (> 0: the phase model's is larger)
STATISTIC_KEYS = {"path_length_rel_err": "path_length", "net_displacement_rel_err":
                  "displacement", "heading_sd_rel_err": "turn_sd",
                  "rms_turn_rate_rel_err": "rms_turn_rate"}


def distribution_report(seq: list[dict], statistics: dict) -> dict:
    """The rung's promise in distribution: each statistic of :func:`motion_statistics`'s as a
    signed relative error against the reference's (None where the reference's is 0 or undefined: e.g. one heading window in
    all, no spread), and the median and 90th percentile of the pathwise errors."""
    out = {}
    for key, stem in STATISTIC_KEYS.items():
        ref, got = statistics[f"{stem}_ref"], statistics[f"{stem}_phase"]
        out[key] = (got - ref) / ref if np.isfinite(ref) and ref != 0 else None
    paths = [r["path_rel_err"] for r in seq]
    headings = [r["heading_err"] for r in seq]
    out.update(median_path_rel_err=float(np.median(paths)),
               median_heading_err=float(np.median(headings)),
               p90_path_rel_err=float(np.quantile(paths, 0.9)),
               p90_heading_err=float(np.quantile(headings, 0.9)))
    return out


def _rung_report(const: list[dict], seq: list[dict], hold: float, window: float, name: str,
                 log: Callable[[str], None]) -> dict:
    """One fast rung's figures against the decoupled model: ``const``, its constant-control
    cases; ``seq``, its sequence cases (``ref`` the decoupled run, ``phase`` the rung's)."""
    turning = [r["turn_rate_rel_err"] for r in const if abs(r["turn_rate"]) >= 0.01]
    out = {
        "speed_rel_err": max(r["speed_rel_err"] for r in const),
        "turn_rate_err": max(r["turn_rate_err"] for r in const),
        "turn_rate_rel_err": max(turning) if turning else None,
        "gamma_r2": min(r["gamma_r2"] for r in const),
        "path_rel_err": max(r["path_rel_err"] for r in seq),
        "heading_err": max(r["heading_err"] for r in seq),
        "path_rel_err_mean": float(np.mean([r["path_rel_err"] for r in seq])),
        "heading_err_mean": float(np.mean([r["heading_err"] for r in seq])),
        "sequences": {"path_rel_err": [r["path_rel_err"] for r in seq],
                      "heading_err": [r["heading_err"] for r in seq]},
        "constant": [{k: v for k, v in r.items()} for r in const],
        "statistics": motion_statistics(seq, hold, window)}
    st = out["statistics"]
    out.update(distribution_report(seq, st))
    log(f"  {name}: statistics: path length {st['path_length_ref']:.2f} vs "
        f"{st['path_length_phase']:.2f} L, net displacement {st['displacement_ref']:.2f} vs "
        f"{st['displacement_phase']:.2f} L, {st['window']:.0f} τ heading change sd "
        f"{st['turn_sd_ref']:.2f} vs {st['turn_sd_phase']:.2f} rad (difference sd "
        f"{st['turn_diff_sd']:.2f}), RMS turning rate {st['rms_turn_rate_ref']:.3f} vs "
        f"{st['rms_turn_rate_phase']:.3f} rad/τ; pathwise median "
        f"{out['median_path_rel_err']:.3f} of the path, {out['median_heading_err']:.3f} rad")
    return out


def _constant_cases(tables: PhaseTables, case: Callable[[np.ndarray], dict], name: str,
                    log: Callable[[str], None]) -> list[dict]:
    """``case(u)`` at every cell centre of :func:`_offgrid_controls`, each logged."""
    out = []
    for u in _offgrid_controls(tables):
        r = case(u)
        out.append(r)
        log(f"  {name}constant u={np.round(u, 3).tolist()}: speed {r['speed']:.5f} vs "
            f"{r['speed_phase']:.5f} L/τ, turning {r['turn_rate']:+.5f} vs "
            f"{r['turn_rate_phase']:+.5f} rad/τ, γ R² {r['gamma_r2']:.5f}")
    return out


def _surrogate_rung(weights, tables: PhaseTables, seeds: list[int], seq: list[dict],
                    hold: float, window: float, log: Callable[[str], None]) -> dict:
    """The surrogate on the phase rung's cases: the same cell centres and the same sequences
    (their decoupled runs reused), all sequences as one array of swimmers."""
    const = _constant_cases(tables, lambda u: S.constant_case(weights, u), "surrogate ", log)
    axes = _axes(tables)
    steps = seq[0]["ref"]["poses"].shape[0] - 1      # the holds _sequences played
    controls = np.stack([F.random_controls(sd, steps, axes) for sd in seeds])
    starts = [sequence_start(sd) for sd in seeds]
    paths = S.surrogate_paths(weights, controls, hold, np.array([k for k, _ in starts]),
                              np.array([h for _, h in starts]))
    cases = []
    for r, path in zip(seq, paths):
        gap = F.path_gap(path, r["ref"])
        cases.append({**{k: r[k] for k in ("path_length", "displacement", "eps", "ref")},
                      "position_err": gap[0] * r["path_length"], "path_rel_err": gap[0],
                      "heading_err": gap[1], "phase": path})
    out = _rung_report(const, cases, hold, window, "surrogate", log)
    out["weights_key"] = weights.key
    return out


def run_fidelity_bench(sequences: int = 20, hold: float = 2.0, duration: float = 100.0,
                       chemoeh_sequences: int = 3, seed: int = 1000, table: str | None = None,
                       long_sequences: int = 5, long_hold: float = 10.0,
                       self_delay: float = 0.01, window: float = 20.0,
                       viscosity_sequences: int = 10, viscosity_hold: float = 4.0,
                       surrogate: str | None = None, surrogate_rung: bool = True,
                       log: Callable[[str], None] = print) -> dict:
    """The fidelity report (module docstring); top-level keys are the fast rung's
    (``fast_rung``: :data:`FAST_RUNG`, the surrogate) worst cases against the decoupled
    model -- speed_rel_err, turn_rate_err, gamma_r2, path_rel_err, heading_err -- and its
    statistics; ``rungs`` holds each fast rung's (phase, surrogate) under the same keys.
    ``surrogate``: a weights file (default: the shipped one); ``surrogate_rung`` False
    leaves it out (the phase rung is then the fast one)."""
    tables = _tables(table)
    log(f"phase table {tables.key}: grid {tables.velocity.shape[:3]}, "
        f"{tables.spec.phases} phases")
    const = _constant_cases(tables, lambda u: F.constant_case(tables, u), "", log)
    seeds = list(range(seed, seed + sequences))
    seq = _sequences(tables, seeds, hold, duration, "decoupled", log)
    rungs = {"phase": _rung_report(const, seq, hold, window, "phase", log)}
    if surrogate_rung:
        weights = load_weights(surrogate) if surrogate else default_weights()
        s, t = weights.spec, tables.spec
        if (s.activity_span, s.max_curvature, s.params) != (t.activity_span, t.max_curvature,
                                                            t.params):
            raise ValueError("surrogate: its spans and swimmer must be the phase table's (the "
                             "cases are played at the same physical controls), got "
                             f"{(s.activity_span, s.max_curvature)} against "
                             f"{(t.activity_span, t.max_curvature)}")
        rungs["surrogate"] = _surrogate_rung(weights, tables, seeds, seq, hold, window, log)
    fast = FAST_RUNG if FAST_RUNG in rungs else "phase"
    report = {"table_key": tables.key, "fast_rung": fast, **rungs[fast],
              "sequences": {"count": sequences, "hold": hold, "duration": duration,
                            "seeds": seeds,
                            "path_length_mean": float(np.mean([r["path_length"] for r in seq])),
                            **rungs[fast]["sequences"]},
              "rungs": rungs}
    if long_sequences:
        long = _sequences(tables, seeds[:long_sequences], long_hold, duration, "decoupled", log)
        report["long_hold"] = {"hold": long_hold, "count": long_sequences,
                               "path_rel_err": max(r["path_rel_err"] for r in long),
                               "heading_err": max(r["heading_err"] for r in long)}
    if self_delay:
        axes = _axes(tables)
        gaps = []
        for sd, r in zip(seeds, seq):
            snap, heading = sequence_start(sd)
            ctrl = F.random_controls(sd, round(duration / hold), axes)
            gaps.append(F.self_gap(tables, ctrl, r["ref"], delay=self_delay, hold=hold,
                                   snapshot=snap, heading=heading))
        report["self"] = {"delay": self_delay, "count": sequences,
                          "path_rel_err": max(g[0] for g in gaps),
                          "heading_err": max(g[1] for g in gaps),
                          "path_rel_err_mean": float(np.mean([g[0] for g in gaps])),
                          "heading_err_mean": float(np.mean([g[1] for g in gaps]))}
        log(f"  decoupled vs itself {self_delay} of a period later: worst path "
            f"{report['self']['path_rel_err']:.3f}, heading {report['self']['heading_err']:.3f} rad")
    if chemoeh_sequences:
        ch = _sequences(tables, seeds[:chemoeh_sequences], hold, duration, "chemoeh", log)
        gaps = [_gap(s["ref"], c["ref"]) for s, c in zip(seq, ch)]
        report["chemoeh"] = {
            "count": chemoeh_sequences,
            "path_rel_err": max(r["path_rel_err"] for r in ch),
            "heading_err": max(r["heading_err"] for r in ch),
            "decoupled_path_rel_err": max(g[0] for g in gaps),
            "decoupled_heading_err": max(g[1] for g in gaps)}
    if tables.spec.viscosity_model and chemoeh_sequences:
        report["viscosity"] = _viscosity_report(tables, seeds[:chemoeh_sequences], hold,
                                                duration, log)
    if viscosity_sequences and SHIPPED_TABLES["bull-sperm-viscosity"].exists():
        report["beyond_decoupling"] = _beyond_decoupling_report(
            list(range(seed, seed + viscosity_sequences)), viscosity_hold, duration, log)
    log(f"worst: speed {report['speed_rel_err']:.4f}, turning {report['turn_rate_err']:.5f} "
        f"rad/τ, γ R² {report['gamma_r2']:.5f}, path {report['path_rel_err']:.3f}, heading "
        f"{report['heading_err']:.3f} rad")
    return report


#: the Sp (× Sp_base) at which the chemoEH viscosity table is held to the constant-control
#: targets: the 5 % decoupling line, a fifth slower, a tenth of the speed
BEYOND_SP = (3.0, 5.0, 8.0)


def _beyond_decoupling_report(seeds: list[int], hold: float, duration: float,
                              log: Callable[[str], None]) -> dict:
    """Section 7 of the module docstring, on the shipped chemoEH viscosity table."""
    from ..phase.table_spec import viscosity_spec
    tables = default_tables(viscosity_spec())
    span = np.log(tables.spec.viscosity_span)
    v = np.linspace(-1.0, 1.0, tables.spec.n_viscosity)
    centres = (v[:-1] + v[1:]) / 2
    centres = centres[centres > np.log(2.0) / span]            # past Sp 2
    at = [F.constant_case(tables, np.array([0.0, 0.0, np.log(sp) / span]), model="chemoeh")
          for sp in BEYOND_SP]
    cells = [F.constant_case(tables, np.array([0.0, 0.0, c]), model="chemoeh")
             for c in centres]
    for sp, r in zip(BEYOND_SP, at):
        log(f"  viscosity table, Sp {sp:g}: speed {r['speed']:.5f} vs {r['speed_phase']:.5f} "
            f"L/τ ({r['speed_rel_err']:.4f}), turning {r['turn_rate_err']:.5f} rad/τ, "
            f"γ R² {r['gamma_r2']:.5f}")
    steps = max(1, round(duration / hold))
    seq = []
    for sd in seeds:
        snap, heading = sequence_start(sd)
        seq.append(F.sequence_case(tables, F.random_controls(sd, steps, (False, False, True)),
                                   hold=hold, snapshot=snap, heading=heading, model="chemoeh"))
    worst_cell = max(cells, key=lambda r: r["speed_rel_err"])
    out = {"table_key": tables.key, "sp": list(BEYOND_SP),
           "speed_rel_err": max(r["speed_rel_err"] for r in at),
           "turn_rate_err": max(r["turn_rate_err"] for r in at),
           "gamma_r2": min(r["gamma_r2"] for r in at),
           "constant": at,
           "cells": {"count": len(cells), "speed_rel_err": worst_cell["speed_rel_err"],
                     "worst_sp": float(tables.spec.viscosity_span ** worst_cell["u"][2]),
                     "turn_rate_err": max(r["turn_rate_err"] for r in cells),
                     "gamma_r2": min(r["gamma_r2"] for r in cells)},
           "sequences": {"count": len(seq), "hold": hold, "duration": duration,
                         "median_path_rel_err": float(np.median([r["path_rel_err"]
                                                                 for r in seq])),
                         "path_rel_err": max(r["path_rel_err"] for r in seq),
                         "heading_err": max(r["heading_err"] for r in seq),
                         "displacement_rel_err": _displacement_rel_err(seq)}}
    log(f"  viscosity table: worst at Sp {BEYOND_SP}: speed {out['speed_rel_err']:.4f}; "
        f"worst cell centre past Sp 2 (Sp {out['cells']['worst_sp']:.2f}): "
        f"{out['cells']['speed_rel_err']:.4f}; random Sp every {hold:g} τ: median path error "
        f"{out['sequences']['median_path_rel_err']:.3f}, mean displacement "
        f"{out['sequences']['displacement_rel_err']:+.3f}")
    return out


def _displacement_rel_err(seq: list[dict]) -> float:
    """Signed relative error of the phase model's mean net displacement (L) against the
    reference's, over the sequences."""
    ref = np.mean([np.hypot(*(r["ref"]["heads"][-1] - r["ref"]["heads"][0])) for r in seq])
    got = np.mean([np.hypot(*(r["phase"]["heads"][-1] - r["phase"]["heads"][0])) for r in seq])
    return float(got / ref - 1)


def _viscosity_report(tables: PhaseTables, seeds: list[int], hold: float, duration: float,
                      log: Callable[[str], None]) -> dict:
    """Section 3b of the module docstring: worst cases over the constant cases off v = 0, the
    same cells at v = 0 (the gap), and the three-axis sequences against chemoEH."""
    model = tables.spec.viscosity_model
    const = [F.constant_case(tables, u, model=model) for u in _viscosity_controls(tables)]
    at_zero = [F.constant_case(tables, np.array([*u[:2], 0.0]), model=model)
               for u in _viscosity_controls(tables)[::4]]
    for r in const + at_zero:
        log(f"  {model} constant u={np.round(r['u'], 3).tolist()}: speed {r['speed']:.5f} vs "
            f"{r['speed_phase']:.5f} L/τ, turning {r['turn_rate']:+.5f} vs "
            f"{r['turn_rate_phase']:+.5f} rad/τ, γ R² {r['gamma_r2']:.5f}")
    seq = _sequences(tables, seeds, hold, duration, model, log, use=(True, True, True))

    def worst(rows: list[dict]) -> dict:
        turning = [r["turn_rate_rel_err"] for r in rows if abs(r["turn_rate"]) >= 0.01]
        return {"speed_rel_err": max(r["speed_rel_err"] for r in rows),
                "turn_rate_err": max(r["turn_rate_err"] for r in rows),
                "turn_rate_rel_err": max(turning) if turning else None,
                "gamma_r2": min(r["gamma_r2"] for r in rows)}

    return {"model": model, **worst(const), "at_v0": worst(at_zero),
            "path_rel_err": max(r["path_rel_err"] for r in seq),
            "heading_err": max(r["heading_err"] for r in seq),
            "constant": const, "constant_v0": at_zero}


def run_phase_speed_bench(swimmers: int = 1024, dt: float = 0.5, table: str | None = None,
                          seed: int = 0, log: Callable[[str], None] = print) -> dict:
    """Raw phase-model steps/s at N = 1 and N = ``swimmers`` against the decoupled model."""
    tables = _tables(table)
    spec = tables.spec
    rng = np.random.default_rng(seed)
    # baseline: the decoupled model, set_params + advance per step
    cycle = limit_cycle("decoupled", spec.params, spec.options(), settle=spec.settle)
    sim = Simulation.restore(cycle.snapshots[0])
    base_steps = max(4, round(20.0 / dt))
    controls = rng.uniform(-1, 1, size=(base_steps, 3)) * np.array([1.0, 1.0, 0.0])
    sim.set_params(spec.point_params(*controls[-1]))   # warm up (compiled kernels, caches)
    sim.advance(sim.t + dt)
    start = time.perf_counter()
    for u in controls:
        sim.set_params(spec.point_params(*u))
        sim.advance(sim.t + dt)
    decoupled = base_steps / (time.perf_counter() - start)

    def phase_rate(n: int, steps: int, parallel: bool = False) -> float:
        ps = PhaseSwimmers(tables, n, parallel=parallel)
        ps.reset(np.ones(n, bool), rng.uniform(0, 1, n), np.zeros((n, 3)))
        ctrl = F.physical(tables, rng.uniform(-1, 1, size=(steps, n, 3)))
        ps.step(ctrl[0], dt)  # compile / warm up
        begin = time.perf_counter()
        for c in ctrl[1:]:
            ps.step(c, dt)
        return n * (steps - 1) / (time.perf_counter() - begin)

    one = phase_rate(1, 2000)
    many = phase_rate(swimmers, 30)
    threads = phase_rate(swimmers, 30, parallel=True)
    report = {"dt": dt, "decoupled_steps_per_s": decoupled, "phase_steps_per_s_n1": one,
              f"phase_steps_per_s_n{swimmers}": many,
              f"phase_steps_per_s_n{swimmers}_parallel": threads,
              "numba_threads": numba.get_num_threads(), "swimmers": swimmers,
              "n1_over_decoupled": one / decoupled, "vector_over_decoupled": many / decoupled,
              "substep": PhaseSwimmers(tables, 1).substep}
    log(f"decoupled {decoupled:.0f} steps/s; phase N=1 {one:.0f} steps/s "
        f"(×{one / decoupled:.0f}); N={swimmers} {many:.0f} swimmer-steps/s "
        f"(×{many / decoupled:.0f}); parallel on {numba.get_num_threads()} threads "
        f"{threads:.0f}")
    return report
