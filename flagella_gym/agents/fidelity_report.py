"""``flagella-gym fidelity-report``: does a rung rank controllers the way the mechanics does?

A panel of chemotaxis controllers (:func:`panel`) plays the default ``Chemotaxis-v0`` task
(the shipped policy's env settings) on the same held-out seeds on every rung asked for.  Per
controller and rung: success rate with its 95 % Wilson interval and mean return with a 95 %
bootstrap interval; per pair of rungs ``"A:B"`` (A judged against the reference B; the
decoupled swimmer is the reference of every pair it is in): Spearman's rank correlation of the
mean returns, SIMPLER's mean maximum rank violation of the success rates and the largest
success gap (:mod:`.ranking`), on the seeds both rungs ran.

The panel spans the behaviours a study would compare: trained policies that saturate (the
shipped one), checkpoints from part-way through its training, policies trained on another
task variant (sensing noise, one recurrent), the scripted curvature controller at several
gains, a constant asymmetry (circling) and random actions.

Episodes are stored as they end (``episodes.jsonl`` in the output folder), so an interrupted
report resumes where it stopped and a rung can be added later; the figures of the published
report are in docs/policy-fidelity.md.
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Callable, Sequence

from ..strict_json import strict
from .evaluation import EpisodeOutcome, compare_policies, summarize_outcomes
from .ranking import compare_rungs, mean_interval, wilson_interval

__all__ = ["panel", "run_fidelity_report", "format_markdown", "REFERENCE_RUNG", "TARGETS",
           "CHECKPOINTS"]

_POLICIES = os.path.join(os.path.dirname(__file__), "policies")

#: Checkpoints of the shipped policy's recipe (agents/chemotaxis-ppo.yml, seed 0; its
#: checkpoint_every of 100 000 steps, rounded down to whole rollouts of its 64 envs), by
#: panel name: part-trained policies, which reach the source in 0.25 and 0.35 of 40
#: phase-rung seeds (the shipped policy, after 4 M steps: 1.00).
CHECKPOINTS = {name: os.path.join(_POLICIES, "chemotaxis-ppo", "checkpoints",
                                  f"model_{steps}_steps.zip")
               for name, steps in (("ppo-100k", 99_968), ("ppo-300k", 299_904))}

#: The rung every pair it is in is judged against.
REFERENCE_RUNG = "decoupled"

#: The fast rung against the decoupled swimmer: the promise a training rung must keep.
TARGETS = {"srcc": 0.9, "mmrv": 0.05, "max_success_gap": 0.10}

RUNG_ORDER = ("phase", "surrogate", "decoupled", "chemoeh")

#: a controller's figures kept per pair of rungs, on the pair's shared seeds
_PAIRED_KEYS = ("success_rate", "mean_return", "success_ci", "return_ci")


def panel(seed: int = 10_000) -> dict[str, tuple[str, Any]]:
    """The controllers, by name, as :func:`~.evaluation.build_policy` specs."""
    from .training import SHIPPED_POLICY
    specs: dict[str, tuple[str, Any]] = {"shipped": ("shipped", SHIPPED_POLICY)}
    for name, path in CHECKPOINTS.items():
        specs[name] = ("trained", path)
    specs["noise-ppo"] = ("trained", os.path.join(_POLICIES, "chemotaxis-noise-ppo",
                                                  "model.zip"))
    specs["noise-lstm"] = ("trained", os.path.join(_POLICIES, "chemotaxis-noise-lstm",
                                                   "model.zip"))
    specs["scripted"] = ("scripted", None)                       # c0 −0.5, gain 0.5
    specs["scripted-gain-0.25"] = ("scripted", {"gain": 0.25})
    specs["scripted-gain-1"] = ("scripted", {"gain": 1.0})
    specs["scripted-c0-0.3"] = ("scripted", {"c0": -0.3, "gain": 0.3})
    specs["constant-asymmetry"] = ("constant", {"asymmetry": -0.5})
    specs["random"] = ("random", seed)
    return specs


def _pairs(rungs: Sequence[str]) -> list[tuple[str, str]]:
    """(tested, reference) for every pair of rungs: the reference is the decoupled rung when
    the pair holds it, else the later of the two in :data:`RUNG_ORDER`."""
    out = []
    for i, a in enumerate(rungs):
        for b in rungs[i + 1:]:
            if a == REFERENCE_RUNG or (b != REFERENCE_RUNG and
                                       RUNG_ORDER.index(a) > RUNG_ORDER.index(b)):
                a, b = b, a
            out.append((a, b))
    return out


def _summary(outcomes: Sequence[EpisodeOutcome]) -> dict:
    """A controller's figures on one rung (JSON-ready)."""
    out = summarize_outcomes(outcomes)
    out["success_ci"] = list(wilson_interval(sum(o.success for o in outcomes), len(outcomes)))
    out["return_ci"] = list(mean_interval([o.episode_return for o in outcomes]))
    return out


class _EpisodeStore:
    """The outcomes so far, one JSON line per episode (``rung``, ``controller`` and the
    :class:`EpisodeOutcome` fields), appended as each episode ends."""

    def __init__(self, path: str | None):
        self.path = path
        self.known: dict[tuple[str, str], list[EpisodeOutcome]] = {}
        if path and os.path.exists(path):
            with open(path) as f:
                for line in f:
                    if line.strip():
                        row = json.loads(line)
                        key = (row.pop("rung"), row.pop("controller"))
                        self.known.setdefault(key, []).append(EpisodeOutcome(**row))

    def done(self, rung: str) -> dict[str, list[EpisodeOutcome]]:
        return {c: out for (r, c), out in self.known.items() if r == rung}

    def writer(self, rung: str) -> Callable[[str, EpisodeOutcome], None] | None:
        if not self.path:
            return None

        def write(controller: str, outcome: EpisodeOutcome) -> None:
            with open(self.path, "a") as f:
                f.write(json.dumps({"rung": rung, "controller": controller,
                                    **dataclasses.asdict(outcome)}) + "\n")
        return write


def run_fidelity_report(rungs: Sequence[str], episodes: int, seed: int = 10_000,
                        rung_episodes: dict[str, int] | None = None,
                        controllers: Sequence[str] | None = None, workers: int = 1,
                        scheduler: str | None = None, out: str | None = None,
                        progress: bool = False, log: Callable[[str], None] = print) -> dict:
    """Play the panel on ``rungs`` and compare them.

    Args:
        rungs: rung names (≥ 2 for any pair), e.g. ``("phase", "decoupled")``.
        episodes: held-out seeds per controller and rung, ``seed … seed + episodes − 1``;
            ``rung_episodes`` sets fewer (or more) for a costly rung, and each pair is judged
            on the seeds both of its rungs ran.
        controllers: a subset of :func:`panel`'s names (default: all).
        workers, scheduler: where the episodes run (:func:`~.evaluation.compare_policies`).
        out: a folder for ``episodes.jsonl`` (read first: a rerun resumes), ``fidelity.json``,
            ``fidelity.md`` and ``fidelity.png``.

    Returns the JSON-ready report: ``controllers`` (name → rung → ``success_rate``,
    ``mean_return``, ``success_ci``, ``return_ci`` and the rest of
    :func:`~.evaluation.summarize_outcomes`), ``pairs`` (``"A:B"`` → ``srcc``, ``mmrv``,
    ``max_success_gap``, ``max_gap_controller``, ``seeds``, and ``paired``: each
    controller's figures on those seeds per rung), ``episodes`` per rung, ``seed``,
    ``targets``; strict JSON (an SRCC of constant scores is None).
    """
    from .training import SHIPPED_CONFIG
    rungs = list(rungs)
    unknown = [r for r in rungs if r not in RUNG_ORDER]
    if unknown or not rungs or len(set(rungs)) != len(rungs):
        raise ValueError(f"rungs must be distinct names from {RUNG_ORDER}, got {rungs}")
    specs = panel(seed)
    names = list(controllers or specs)
    if [n for n in names if n not in specs]:
        raise ValueError(f"controllers must be names from {tuple(specs)}, got {names}")
    counts = {r: (rung_episodes or {}).get(r, episodes) for r in rungs}
    if out:
        os.makedirs(out, exist_ok=True)
    store = _EpisodeStore(os.path.join(out, "episodes.jsonl") if out else None)
    outcomes: dict[str, dict[str, list[EpisodeOutcome]]] = {}
    for rung in rungs:
        log(f"{rung}: {len(names)} controllers × {counts[rung]} seeds from {seed}")
        outcomes[rung] = compare_policies(
            {n: specs[n] for n in names}, SHIPPED_CONFIG.env_id,
            dict(SHIPPED_CONFIG.env_kwargs, model=rung), counts[rung], seed, workers=workers,
            progress=progress, scheduler=scheduler, done=store.done(rung),
            on_outcome=store.writer(rung))
    report: dict = {"rungs": rungs, "episodes": counts, "seed": seed,
                    "env_id": SHIPPED_CONFIG.env_id,
                    "env_kwargs": {k: v for k, v in SHIPPED_CONFIG.env_kwargs.items()
                                   if k != "model"},
                    "reference": REFERENCE_RUNG, "targets": TARGETS,
                    "controllers": {n: {r: _summary(outcomes[r][n]) for r in rungs}
                                    for n in names},
                    "pairs": {}}
    for tested, reference in _pairs(rungs):
        shared = min(counts[tested], counts[reference])
        on = {r: {n: _summary(outcomes[r][n][:shared]) for n in names}
              for r in (tested, reference)}
        pair = compare_rungs(on[reference], on[tested])
        pair["seeds"] = shared
        # each controller on the paired seeds alone (what the pair's numbers are made of)
        pair["paired"] = {n: {r: {k: on[r][n][k] for k in _PAIRED_KEYS}
                              for r in (tested, reference)} for n in names}
        report["pairs"][f"{tested}:{reference}"] = pair
        log(f"{tested} against {reference} on {shared} paired seeds: SRCC {pair['srcc']:.2f}, "
            f"MMRV {pair['mmrv']:.3f}, largest success gap {pair['max_success_gap']:.2f} "
            f"({pair['max_gap_controller']})")
    report = strict(report)          # an SRCC of constant scores is NaN: None
    if out:
        with open(os.path.join(out, "fidelity.json"), "w") as f:
            json.dump(report, f, indent=1)
        with open(os.path.join(out, "fidelity.md"), "w") as f:
            f.write(format_markdown(report))
        from ..figures.policy_fidelity import plot_fidelity
        plot_fidelity(report, os.path.join(out, "fidelity.png"))
    return report


def format_markdown(report: dict) -> str:
    """Two Markdown tables: each controller's success [95 % CI] and mean return per rung;
    each pair's SRCC, MMRV and largest success gap against the targets."""
    rungs = report["rungs"]
    lines = ["| controller | " + " | ".join(f"{r}: success | {r}: mean return" for r in rungs)
             + " |", "|---|" + "---|---|" * len(rungs)]
    for name, by_rung in report["controllers"].items():
        cells = []
        for r in rungs:
            c = by_rung[r]
            cells.append(f"{c['success_rate']:.2f} [{c['success_ci'][0]:.2f}, "
                         f"{c['success_ci'][1]:.2f}]")
            cells.append(f"{c['mean_return']:.2f} [{c['return_ci'][0]:.2f}, "
                         f"{c['return_ci'][1]:.2f}]")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    t = report["targets"]
    lines += ["", f"| rungs (tested:reference) | paired seeds | SRCC (≥ {t['srcc']}) | "
              f"MMRV (≤ {t['mmrv']}) | largest success gap (≤ {t['max_success_gap']:.2f}) |",
              "|---|---|---|---|---|"]
    for key, p in report["pairs"].items():
        srcc = "–" if p["srcc"] is None else f"{p['srcc']:.2f}"   # constant scores
        lines.append(f"| {key} | {p['seeds']} | {srcc} | {p['mmrv']:.3f} | "
                     f"{p['max_success_gap']:.2f} ({p['max_gap_controller']}) |")
    return "\n".join(lines) + "\n"
