"""The package's import structure: no cycles, layers that depend one way, and the robot-side
modules (networks, ONNX policy) importable without the simulator or the data pipeline."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

#: Each layer of ``fcbv`` and the layers it may import (docs/architecture.md). The shared words
#: (vocabulary, config, io, wandb_run; wandb_run uses io) are below everything; the simulator knows nothing of learning;
#: the networks need only the label semantics of the data; policies wrap networks and produce
#: the simulator's actions; data collection runs policies; eval, zoo and the CLI sit on top (the
#: trainer reads the zoo for ``--ckpt_path zoo:NAME``).
LAYERS: dict[str, set[str]] = {
    "vocabulary": set(),
    "io": set(),
    "config": set(),
    "wandb_run": {"io"},  # whether and how a command logs to W&B; its warning is one line (io.one_line)
    "sim": {"vocabulary", "io", "config", "wandb_run"},
    "data.labels": {"vocabulary", "io", "config", "wandb_run"},  # what an annotated transition's labels mean
    "zoo.hub": {"io", "config"},  # the zoo's manifest, cache and downloads: a zoo:NAME reference resolved anywhere
    "models": {"vocabulary", "io", "config", "wandb_run", "data.labels", "zoo.hub"},
    "policy": {"vocabulary", "io", "config", "wandb_run", "sim", "models", "zoo.hub"},
    "data": {"vocabulary", "io", "config", "wandb_run", "sim", "models", "policy", "zoo.hub"},
    "eval": {"vocabulary", "io", "config", "wandb_run", "sim", "models", "policy", "data", "zoo.hub"},
    "zoo": {"vocabulary", "io", "config", "wandb_run", "sim", "models", "policy", "data", "zoo.hub"},
    "trainer": {"vocabulary", "io", "config", "wandb_run", "sim", "models", "policy", "data", "zoo", "zoo.hub"},
    "cli": {"vocabulary", "io", "config", "wandb_run", "sim", "models", "policy", "data", "trainer", "eval", "zoo", "zoo.hub"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in (SRC / "fcbv").rglob("*.py"):
        parts = path.relative_to(SRC).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imported(tree: ast.Module) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement, at module level or inside functions, except ``if TYPE_CHECKING:``."""
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped.update(id(n) for n in ast.walk(node))
    return [n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) and id(n) not in skipped]


def import_graph() -> dict[str, set[str]]:
    """``fcbv`` module -> the ``fcbv`` modules it imports (anywhere in its file)."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        for node in _imported(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                    base = ".".join(package[: len(package) - node.level + 1] + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                targets = [a.name for a in node.names]
            for target in targets:
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    deps.add(target)
        graph[name] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) < 2:
        return ""
    if parts[1] == "data" and len(parts) > 2 and parts[2] == "labels":
        return "data.labels"
    if parts[1] == "zoo" and len(parts) > 2 and parts[2] in ("hub", "fetch"):
        return "zoo.hub"
    return parts[1]


def test_the_graph_sees_module_and_function_level_imports():
    graph = import_graph()
    assert "fcbv.sim.env" in graph["fcbv.data.collect"]  # module level
    assert "fcbv.policy.torch_backend" in graph["fcbv.policy.factory"]  # inside a function
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_src_has_no_import_cycle():
    found = cycles(import_graph())
    assert not found, "import cycles (each must be broken, not hidden in a function): " + "; ".join(" <-> ".join(c) for c in found)


def test_layers_depend_one_way():
    wrong = []
    for module, deps in import_graph().items():
        layer = _layer(module)
        if layer in ("", "__main__"):
            continue
        allowed = LAYERS[layer] | {layer}
        if allowed & {"data", "models"}:
            allowed.add("data.labels")
        for dep in deps:
            target = _layer(dep)
            if target and target not in allowed:
                wrong.append(f"{module} -> {dep}")
    assert not wrong, "imports against the layering of docs/architecture.md: " + ", ".join(sorted(wrong))


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys\n{statement}\nprint('\\n'.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"})
    return set(out.stdout.split())


SIMULATOR_AND_DATA = ("warp", "trimesh", "shapely", "fcbv.sim", "fcbv.data.collect", "fcbv.policy.oracle", "fcbv.data.datamodule")


@pytest.mark.parametrize("module", ["fcbv.models.fcbv_net", "fcbv.models.sim_sf", "fcbv.models.features", "fcbv.policy.torch_backend",
                                    "fcbv.policy.export"])
def test_the_networks_load_without_the_simulator_or_the_data_pipeline(module):
    loaded = _loaded_after(f"import {module}")
    assert module in loaded
    assert not loaded & set(SIMULATOR_AND_DATA), f"{module} pulls in {sorted(loaded & set(SIMULATOR_AND_DATA))}"


def test_the_onnx_policy_needs_neither_torch_nor_the_simulator():
    loaded = _loaded_after("import fcbv.policy.onnx, fcbv.policy.cloud, fcbv.policy.depth")
    assert not loaded & {"torch", "lightning", "torch_geometric", *SIMULATOR_AND_DATA}, sorted(loaded & {"torch", *SIMULATOR_AND_DATA})


def test_every_module_compiles_without_a_syntax_warning():
    """An invalid escape in a docstring (``"\\frac"`` outside a raw string) is a SyntaxWarning
    today and an error in a later Python, and turns ``\\b``, ``\\f`` into control characters in
    the rendered math."""
    import warnings

    found = []
    for path in sorted(SRC.rglob("*.py")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            compile(path.read_text(), str(path), "exec")
        found += [f"{path.relative_to(SRC)}:{w.lineno}: {w.message}" for w in caught]
    assert not found, found
