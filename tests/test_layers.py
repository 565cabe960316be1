"""The layers a newcomer can rely on, checked on the source itself (AST, no imports run)."""

import ast
import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "penrisk"


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts).removesuffix(".__init__")
        yield name, path, ast.parse(path.read_text(), filename=str(path))


def _imports(tree):
    """``(module, [names])`` of every import, at any depth (lazy imports included)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


def test_core_imports_nothing_above_it():
    # penrisk.errors is the one leaf below every layer: the base of every named error.
    bad = []
    for name, path, tree in _modules():
        if not name.startswith("penrisk.core"):
            continue
        for module, _ in _imports(tree):
            if module.startswith("penrisk") and not (
                    module.startswith("penrisk.core") or module == "penrisk.errors"):
                bad.append(f"{name} imports {module}")
    assert bad == []


def test_no_module_imports_another_modules_private_names():
    bad = []
    for name, path, tree in _modules():
        for module, names in _imports(tree):
            if not module.startswith("penrisk") or module == name:
                continue
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private:
                bad.append(f"{name} imports {', '.join(private)} from {module}")
    assert bad == []


def test_an_effect_module_does_not_import_the_registry_back():
    for name, path, tree in _modules():
        if name.startswith("penrisk.effects.library") or name == "penrisk.effects.effect":
            modules = [m for m, _ in _imports(tree)]
            assert "penrisk.effects.registry" not in modules, name


def test_the_library_is_complete_on_import():
    code = ("import penrisk.effects as e; "
            "print(sorted(e.LIBRARY))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "cohesion" in out and "nose_ogive" in out
