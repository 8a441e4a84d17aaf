"""The layers of the package: every module imports only from its own layer or the ones below.

The layers, bottom up (docs/architecture.md): errors/validation/io; robots and trajectories;
nodes; controllers; engine; experiment, paper, sweep and bench; plots and viz; commands; cli.
Imports inside functions count as much as those at the top; only ``if TYPE_CHECKING:`` imports
are left out, since they never run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"framework": "rbfnn", "robots": "rbfnn.robots", "trajectories": "rbfnn.trajectories"}

#: Bottom up. A module belongs to the layer of the longest prefix that names it.
LAYERS = [
    ("errors/validation/io", ["rbfnn.errors", "rbfnn.validation", "rbfnn.io", "rbfnn.progress",
                              "rbfnn.parallel", "rbfnn.metrics", "rbfnn.result",
                              "rbfnn.deprecation", "rbfnn.realtime.protocol"]),
    ("robots and trajectories", ["rbfnn.robots", "rbfnn.trajectories"]),
    ("nodes", ["rbfnn.rbf", "rbfnn.nodes", "rbfnn.capacity", "rbfnn.sampled_loop"]),
    ("controllers", ["rbfnn.controllers", "rbfnn.defaults"]),
    ("engine", ["rbfnn.engine", "rbfnn.simulator", "rbfnn.batch", "rbfnn.identification",
                "rbfnn.realtime"]),
    ("experiment, paper and sweep", ["rbfnn.experiment", "rbfnn.paper", "rbfnn.published",
                                     "rbfnn.sweep", "rbfnn.bench", "rbfnn.realtime.session"]),
    ("plots and viz", ["rbfnn.plots", "rbfnn.viz"]),
    ("commands", ["rbfnn.commands"]),
    ("cli", ["rbfnn.cli"]),
]  # fmt: skip


def layer_of(module: str) -> int | None:
    best, layer = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, layer = len(p), i
    return layer


def modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for folder, pkg in FOLDERS.items():
        for f in (ROOT / folder).rglob("*.py"):
            parts = [
                p for p in f.relative_to(ROOT / folder).with_suffix("").parts if p != "__init__"
            ]
            out[".".join([pkg, *parts])] = (f, f.name == "__init__.py")
    return out


def _type_checking(tree: ast.AST) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:``."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                skip.update(id(n) for n in ast.walk(sub))
    return skip


def imports(module: str, path: Path, is_pkg: bool) -> list[tuple[int, str]]:
    """(line, imported module) of every import of the project's modules that runs."""
    tree = ast.parse(path.read_text())
    skip = _type_checking(tree)
    base = module if is_pkg else module.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            target = node.module or ""
            if node.level:
                up = base
                for _ in range(node.level - 1):
                    up = up.rpartition(".")[0]
                target = f"{up}.{node.module}" if node.module else up
            names = [f"{target}.{a.name}" for a in node.names]
            out += [(node.lineno, n if n in MODULES else target) for n in names]
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
    return [(line, m) for line, m in out if m == "rbfnn" or m.startswith("rbfnn.")]


MODULES = modules()


def test_every_module_has_a_layer():
    missing = sorted(m for m in MODULES if m != "rbfnn" and layer_of(m) is None)
    assert not missing, f"modules without a layer in tests/test_architecture.py: {missing}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m != "rbfnn"))
def test_imports_go_down_the_layers(module):
    path, is_pkg = MODULES[module]
    mine = layer_of(module)
    up = []
    for line, target in imports(module, path, is_pkg):
        if target == "rbfnn":  # the package's own face, which imports every layer
            up.append(f"line {line}: imports the rbfnn package itself; import the module")
            continue
        theirs = layer_of(target)
        if theirs is not None and theirs > mine:
            up.append(f"line {line}: {target} ({LAYERS[theirs][0]})")
    assert not up, f"{module} ({LAYERS[mine][0]}) imports from above: " + "; ".join(up)


def test_the_checker_sees_an_upward_import(tmp_path):
    """A lower module importing a higher one, even inside a function, is found."""
    f = tmp_path / "fake.py"
    f.write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from rbfnn.cli import main\n"
        "def g():\n    from ..plots import run_figures\n"
    )
    found = imports("rbfnn.engine.fake", f, is_pkg=False)
    assert found == [(5, "rbfnn.plots.run_figures")] or found == [(5, "rbfnn.plots")]
    assert layer_of(found[0][1]) > layer_of("rbfnn.engine.fake")
