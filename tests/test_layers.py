"""The package's folders are its layers: a module imports only from its own layer and the ones below.

Every import is read from the source (function-local ones included), so a lazy import cannot hide
an upward dependency either.
"""

from __future__ import annotations

import ast

from conftest import REPO

PACKAGE = REPO / "uar_pin"
# bottom to top: a layer may import from itself and from every layer before it
LAYERS = ("core", "robot", "dynamics", "control", "sim", "scenario", "export", "tuning", "jobs", "cli")


def _module_name(path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path):
    """(line, absolute module) of every uar_pin import in ``path``."""
    name = _module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if node.module is None:   # from . import x: x is a module of the package
                for alias in node.names:
                    yield node.lineno, f"{target}.{alias.name}"
            else:
                yield node.lineno, target
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name


def _layer(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "uar_pin" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in LAYERS else None


def test_every_module_belongs_to_a_layer():
    stray = [str(p.relative_to(REPO)) for p in PACKAGE.rglob("*.py")
             if p.parent != PACKAGE or p.stem not in ("__init__", "cli")
             if _layer(_module_name(p)) is None]
    assert not stray, f"modules outside the layers {LAYERS}: {stray}"


def test_no_module_imports_from_a_higher_layer():
    upward = []
    for path in PACKAGE.rglob("*.py"):
        own = _layer(_module_name(path))
        if own is None:       # uar_pin/__init__.py: lazy re-exports only (no import statements of modules)
            continue
        for line, target in _imports(path):
            other = _layer(target)
            if other is not None and LAYERS.index(other) > LAYERS.index(own):
                upward.append(f"{path.relative_to(REPO)}:{line} ({own}) imports {target} ({other})")
    assert not upward, "imports from a higher layer:\n" + "\n".join(upward)


def test_the_package_root_imports_nothing_heavy():
    """``import uar_pin`` (and so ``uar --help``) must not load Pinocchio, CasADi or matplotlib."""
    import subprocess
    import sys

    code = ("import sys, uar_pin, uar_pin.cli, uar_pin.core.errors; "
            "print(' '.join(m for m in ('pinocchio', 'casadi', 'matplotlib', 'numpy') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    assert run.stdout.strip() == "", f"import uar_pin loaded {run.stdout.strip()}"
