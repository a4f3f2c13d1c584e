"""The part of the two registries an env's stages execute: its kind's module and its schemes'.

The env kinds (:mod:`pcrl.envs`) and the reward schemes (:mod:`pcrl.rl.rewards`) find their
modules by themselves, so a stage that imports a registry imports every kind or scheme module.
What one env's stage *computes* depends only on its own kind and the schemes it lists, so a stage
depends on those through two small files the first stage (``check_params``) writes for the env:

- ``models/<env>/code/kind.json``: the files its kind's module executes, with their digests;
- ``models/<env>/code/schemes.json``: the same for the modules of the schemes ``ppo.schemes`` lists.

A new kind or scheme module, or an edit to another env's kind, leaves both files of every other
env byte for byte as they were, so DVC keeps that env's stages current; the provenance check
(:mod:`pcrl.reporting.provenance`) reads a stage's dep on one of them as the files it lists.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from pcrl.codebase import ROOT, digest, transitive_files

CODE = {"kind": "models/{env}/code/kind.json", "schemes": "models/{env}/code/schemes.json"}
"""The two files, by the registry they stand for; ``{env}`` is the env's name."""


def kind_module(cfg: Any) -> str:
    """The module that defines the kind of env block ``cfg``: the one whose ``KIND`` it is."""
    from pcrl.envs import KINDS

    kind = KINDS[cfg.kind]
    return next(name for name, module in sorted(sys.modules.items())
                if name.startswith("pcrl.envs.") and getattr(module, "KIND", None) is kind)  # fmt: skip


def scheme_modules(cfg: Any) -> list[str]:
    """The modules of the schemes env block ``cfg`` lists, in its order."""
    from pcrl.rl.rewards import SCHEMES

    return list(dict.fromkeys(SCHEMES[name].build.__module__ for name in cfg.ppo.schemes))


def registry_modules(registry: str, cfg: Any) -> list[str]:
    """The modules the env's part of ``registry`` (a key of :data:`CODE`) starts from."""
    return [kind_module(cfg)] if registry == "kind" else scheme_modules(cfg)


def registry_files(registry: str, cfg: Any, root: Path = ROOT) -> list[str]:
    """The project files the env's part of ``registry`` (a key of :data:`CODE`) executes, relative
    to ``root``: its modules with all they import, not the modules the registry discovers besides."""
    return sorted(transitive_files(registry_modules(registry, cfg), root, discover=False))


def registry_record(registry: str, cfg: Any, root: Path = ROOT) -> dict[str, Any]:
    """What ``models/<env>/code/<registry>.json`` holds: the modules and each file's digest."""
    files = registry_files(registry, cfg, root)
    return {"modules": registry_modules(registry, cfg), "files": {f: digest((root / f).read_bytes()) for f in files}}


def registry_of(dep: str, env: str) -> str | None:
    """The registry a stage's dep stands for (``models/umaze/code/kind.json`` -> ``kind``), or None."""
    return next((name for name, path in CODE.items() if dep == path.format(env=env)), None)
