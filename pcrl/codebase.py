"""The project's own modules a program can execute, found by reading the imports, and their digest.

DVC's code deps of each stage (``tests/test_dvc_deps.py``), the key of a PPO run
(``pcrl.rl.receipts``) and the provenance check (``pcrl.reporting.provenance``) all come from this
one derivation: a module counts with everything it imports, function-level imports included, the
packages whose ``__init__`` Python runs on the way, and, for a package that discovers its modules
(``pkgutil.iter_modules(__path__)``: the reward schemes, the env kinds), every module in it.
"""

from __future__ import annotations

import ast
import hashlib
import json
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
"""The checkout: the folder holding ``pcrl/`` and ``stages/``."""
PACKAGES = ("pcrl", "stages")
"""Top-level packages whose modules are the project's code."""
DISCOVERS = "pkgutil.iter_modules(__path__)"


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def module_file(name: str, root: Path = ROOT) -> Path | None:
    """The file of project module ``name`` (``pcrl.envs`` -> ``pcrl/envs/__init__.py``), or None."""
    base = root.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def imported_modules(path: Path, root: Path = ROOT, discover: bool = True) -> set[str]:
    """Project modules the file ``path`` imports anywhere in it, with the packages on the way
    (and, with ``discover``, every module of a package that discovers its modules)."""
    module = ".".join(path.relative_to(root).with_suffix("").parts)
    package = module.removesuffix(".__init__") if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative import
                base = ".".join([*package.split(".")[: len(package.split(".")) - node.level + 1], base]).strip(".")
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)  # `from pcrl import cli`
    out = set()
    for name in names:
        if name.split(".")[0] in PACKAGES and module_file(name, root) is not None:
            parts = name.split(".")
            out.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    if discover and path.name == "__init__.py" and DISCOVERS in path.read_text():
        out.update(f"{package}.{f.stem}" for f in path.parent.glob("*.py") if f.name != "__init__.py")
    return {name for name in out if module_file(name, root) is not None}


def transitive_files(modules: str | Iterable[str], root: Path = ROOT, discover: bool = True) -> set[str]:
    """Every project file that importing (or ``python -m``) ``modules`` can execute, relative to
    ``root``. ``discover=False`` leaves out the modules a registry finds by itself unless something
    imports them: what one PPO run executes of the reward schemes and env kinds."""
    todo = []
    for module in [modules] if isinstance(modules, str) else modules:
        parts = module.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts) + 1)]  # `-m a.b` runs a/__init__.py first
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        path = module_file(name, root)
        if path is None:
            raise ModuleNotFoundError(f"{name}: not a module of {', '.join(PACKAGES)} under {root}")
        todo.extend(imported_modules(path, root, discover))
    return {module_file(name, root).relative_to(root).as_posix() for name in seen}


def files_digest(files: Iterable[str], root: Path = ROOT) -> str:
    """One digest over the files' paths (relative to ``root``) and contents."""
    entries = [[name, digest((root / name).read_bytes())] for name in sorted(files)]
    return digest(json.dumps(entries).encode())
