"""The layout a maintainer relies on: imports that run one way, old import paths that still
work, documents that exist where they are cited, and user pages without history."""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
PACKAGE = ROOT / "flagella_gym"


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    is_package = parts[-1] == "__init__"
    return ".".join(parts[:-1] if is_package else parts), is_package


def import_graph() -> dict[str, set[str]]:
    """Module → the package modules it imports, imports inside functions included (a
    ``from X import name`` counts as importing ``X.name`` when that is a module)."""
    modules = {_module_name(p)[0]: p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                candidates = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[:len(base) - node.level + 1]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                # ``from X import name``: the module X.name if there is one, else X
                candidates = [f"{source}.{a.name}" if f"{source}.{a.name}" in modules
                              else source for a in node.names]
            else:
                continue
            for candidate in candidates:
                while candidate and candidate not in modules and "." in candidate:
                    candidate = candidate.rsplit(".", 1)[0]
                if candidate in modules and candidate != name:
                    targets.add(candidate)
        graph[name] = targets
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_import_graph_has_no_cycle():
    graph = import_graph()
    assert len(graph) > 100 and "flagella_gym.simulation.driver" in graph
    assert cycles(graph) == []
    # the checker sees a cycle where there is one
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


#: layer of each package, lowest first: a module may import its own layer and those below
LAYERS = [
    ("flagella_gym.registry", "flagella_gym._numba_cache", "flagella_gym._moved",
     "flagella_gym.parameters"),
    ("flagella_gym.physics", "flagella_gym.analysis"),
    ("flagella_gym.numerics",),
    ("flagella_gym.models",),
    ("flagella_gym.simulation", "flagella_gym.baseline"),
    ("flagella_gym.sweeps", "flagella_gym.fitting", "flagella_gym.phase",
     "flagella_gym.surrogate"),
    ("flagella_gym.rungs",),
    ("flagella_gym.envs",),
    ("flagella_gym.agents", "flagella_gym.recording", "flagella_gym.figures",
     "flagella_gym.bench", "flagella_gym.demo", "flagella_gym.cli", "flagella_gym"),
]


def _layer(module: str) -> int:
    best, level = -1, None
    for k, names in enumerate(LAYERS):
        for prefix in names:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, level = len(prefix), k
    assert level is not None, f"{module} is in no layer"
    return level


def test_imports_run_one_way_through_the_layers():
    # physics → numerics → models → simulation → rungs → envs → agents, recording, bench, cli;
    # the env's frame is the one figure drawn from below (env.render), and draws only the env
    # it is handed
    upward = [(m, t) for m, targets in import_graph().items() for t in targets
              if _layer(t) > _layer(m) and t != "flagella_gym.figures.env_frame"]
    assert upward == []


#: paths a user may have imported before the modules moved (and the README's examples)
OLD_PATHS = ["flagella_gym.results", "flagella_gym.simulation_batch", "flagella_gym.control_ramp",
             "flagella_gym.envs.limit_cycle", "flagella_gym.sweep_grid", "flagella_gym.plotting",
             "flagella_gym.envs.rungs", "flagella_gym.envs.spans", "flagella_gym.phase.rung",
             "flagella_gym.phase.vector_env", "flagella_gym.phase.tables",
             "flagella_gym.physics.rd", "flagella_gym.physics.decoupled",
             "flagella_gym.analysis.fitting", "flagella_gym.analysis.batch_fit"]


@pytest.mark.parametrize("old", OLD_PATHS)
def test_an_old_import_path_gives_the_module_now_holding_it(old):
    from flagella_gym._moved import MOVED
    assert importlib.import_module(old) is importlib.import_module(MOVED[old])


def test_the_documented_names_import_from_their_documented_paths():
    import flagella_gym
    from flagella_gym.phase.tables import tables_for          # noqa: F401  (old path)
    from flagella_gym.results import head_frame_centreline, load, save  # noqa: F401
    from flagella_gym.simulation import Simulation, SolverOptions, simulate, simulate_rd
    from flagella_gym.simulation.driver import Simulation as Driver
    assert flagella_gym.preset("bull-sperm").mu_a == 2000.0
    assert Simulation is Driver and callable(simulate) and callable(simulate_rd)
    assert SolverOptions().points == 101
    import flagella_gym.envs.spans as spans
    assert spans.MAX_SPANS["activity_span"] == 3.0


def _links(text: str) -> list[str]:
    return [m for m in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
            if not re.match(r"[a-z]+://", m)]


def test_every_document_a_page_or_docstring_cites_exists():
    pages = [ROOT / "README.md", ROOT / "agents" / "README.md",
             *sorted((ROOT / "docs").glob("*.md"))]
    missing = []
    for page in pages:
        for link in _links(page.read_text()):
            if not (page.parent / link).exists():
                missing.append(f"{page.relative_to(ROOT)} → {link}")
    cited = re.compile(r"\b((?:docs|agents|examples|tests)/[\w./-]+\.(?:md|py|yml|png|json))")
    for path in [*PACKAGE.rglob("*.py"), *(ROOT / "tests").glob("*.py"),
                 *(ROOT / "examples").glob("*.py")]:
        for name in cited.findall(path.read_text()):
            if not (ROOT / name).exists():
                missing.append(f"{path.relative_to(ROOT)} → {name}")
    assert missing == []
    assert "MODEL.md" not in "".join(p.read_text() for p in pages)


def test_the_user_pages_hold_current_facts_only():
    # no dates, no issue numbers, no lines over 300 characters (history is CHANGELOG.md's)
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        if page.name == "benchmarks.md":        # generated; it names the date it was measured
            continue
        text = page.read_text()
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b", text), page.name
        assert not re.search(r"\bissues? \d+", text, re.IGNORECASE), page.name
        assert max(map(len, text.splitlines())) <= 300, page.name
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert changelog.startswith("# Changelog") and "## [Unreleased]" in changelog
